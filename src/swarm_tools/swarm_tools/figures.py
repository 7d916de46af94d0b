"""The paper's figures 3-7 and the run's own from its arrays, with matplotlib (Agg). Pure.

Each figure has a `*_figure` function that returns the matplotlib Figure (the tests read back
what it drew from its artists) and a saver that writes it as PNG.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swarm_common.grid import Field  # noqa: E402


def _density(ax, field: Field, workspace: np.ndarray) -> None:
    xmin, ymin, xmax, ymax = field.grid.bounds()
    ax.imshow(field.data, origin='lower', extent=(xmin, xmax, ymin, ymax), cmap='inferno',
              interpolation='nearest')
    ws = np.vstack([workspace, workspace[:1]])
    ax.plot(ws[:, 0], ws[:, 1], 'w-', lw=0.8)
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')


def _save(fig, path: Path) -> None:
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig3_figure(snaps: Sequence, workspace: np.ndarray):
    """Fig. 3: configuration at four instants: spill, the partition of the covering agents
    (cyan cells, gid 'cell'), covering agents (white stars, 'covering'), agents in transit to,
    at or back from the refill ship (orange circles, 'away': out of the partition, no cell)
    and the covering agents' centroids."""
    cols = len(snaps)
    fig, axes = plt.subplots(1, cols, figsize=(4.2 * cols, 4.4))
    for ax, s in zip(np.atleast_1d(axes), snaps):
        _density(ax, s.field, workspace)
        cov = s.covering_mask()
        for cell, on in zip(s.cells, cov):
            if on and len(cell) >= 3:
                c = np.vstack([cell, cell[:1]])
                ax.plot(c[:, 0], c[:, 1], 'c-', lw=0.7, gid='cell')
        ax.plot(s.positions[cov, 0], s.positions[cov, 1], 'w*', ms=9, label='UAV covering',
                gid='covering')
        ax.plot(s.centroids[cov, 0], s.centroids[cov, 1], 'g.', ms=6, label='centroid',
                gid='centroid')
        if not cov.all():
            ax.plot(s.positions[~cov, 0], s.positions[~cov, 1], 'o', color='tab:orange',
                    mfc='none', ms=7, label='UAV in transit / refilling', gid='away')
        ax.set_title(f't = {s.t:.0f} s ({int(cov.sum())} covering, {int((~cov).sum())} away)')
        ax.legend(loc='upper right', fontsize=7)
    fig.tight_layout()
    return fig


def fig3_snapshots(snaps: Sequence, workspace: np.ndarray, path: Path) -> None:
    _save(fig3_figure(snaps, workspace), path)


def fig4_centroids(times: np.ndarray, centroids: np.ndarray, path: Path) -> None:
    """Fig. 4: x and y of every cell centroid versus time."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for i in range(centroids.shape[1]):
        axes[0].plot(times, centroids[:, i, 0], lw=0.9, label=f'{i}')
        axes[1].plot(times, centroids[:, i, 1], lw=0.9)
    axes[0].set_ylabel('C_x [m]')
    axes[1].set_ylabel('C_y [m]')
    axes[1].set_xlabel('t [s]')
    axes[0].legend(ncol=5, fontsize=7)
    fig.suptitle('Centroids of the Voronoi cells (Fig. 4)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig5_errors(times: np.ndarray, errors: np.ndarray, tolerance: float, path: Path) -> None:
    """Fig. 5: tracking error |e_i| of each agent versus time, log scale, with the tolerance."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for i in range(errors.shape[1]):
        ax.semilogy(times, np.maximum(errors[:, i], 1e-6), lw=0.9, label=f'{i}')
    ax.axhline(tolerance, color='k', ls='--', lw=0.8, label='tolerance')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('|e_i| [m]')
    ax.legend(ncol=6, fontsize=7)
    ax.set_title('Tracking errors (Fig. 5)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig6_figure(times: np.ndarray, cost: np.ndarray):
    """Fig. 6: coverage cost H of eq. 6 versus time (floored at 1e-12 for the log axis)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(times, np.maximum(cost, 1e-12), gid='cost')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('H [m * m^4]')
    ax.set_title('Coverage cost (Fig. 6)')
    fig.tight_layout()
    return fig


def fig6_cost(times: np.ndarray, cost: np.ndarray, path: Path) -> None:
    _save(fig6_figure(times, cost), path)


def fig7_actuation(snap, workspace: np.ndarray, radius: float, path: Path) -> None:
    """Fig. 7: every agent's actuation circle S_i of radius h tan(angle/2) over the spill."""
    fig, ax = plt.subplots(figsize=(6, 6))
    _density(ax, snap.field, workspace)
    for p in snap.positions:
        ax.add_patch(plt.Circle(p, radius, fill=False, color='c', lw=1.0))
    ax.plot(snap.positions[:, 0], snap.positions[:, 1], 'w*', ms=6)
    # Zoom on the slick: the circles are small next to the workspace.
    d = snap.field.data
    if d.max() > 0:
        ys, xs = np.nonzero(d > 0.01 * d.max())
        g = snap.field.grid
        pad = 2 * radius + 1.0
        ax.set_xlim(g.origin_x + g.resolution * xs.min() - pad, g.origin_x + g.resolution * xs.max() + pad)
        ax.set_ylim(g.origin_y + g.resolution * ys.min() - pad, g.origin_y + g.resolution * ys.max() + pad)
    ax.set_title(f'Actuation regions at t = {snap.t:.0f} s (Fig. 7)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def dose_figure(dose: Field, oil: Field, workspace: np.ndarray):
    """The accumulated dispersant dose map (the image, gid 'dose'), with the final slick's
    outline at 1 % of its peak (gid 'slick')."""
    fig, ax = plt.subplots(figsize=(6, 6))
    xmin, ymin, xmax, ymax = dose.grid.bounds()
    im = ax.imshow(dose.data, origin='lower', extent=(xmin, xmax, ymin, ymax), cmap='viridis',
                   interpolation='nearest')
    im.set_gid('dose')
    fig.colorbar(im, ax=ax, label=f'dose [{dose.unit}]')
    if oil.data.max() > 0:
        gx, gy = oil.grid.x_centres(), oil.grid.y_centres()
        cs = ax.contour(gx, gy, oil.data, levels=[0.01 * oil.data.max()], colors='w',
                        linewidths=0.8)
        cs.set_gid('slick')
    ws = np.vstack([workspace, workspace[:1]])
    ax.plot(ws[:, 0], ws[:, 1], 'k-', lw=0.8, gid='workspace')
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_title(f'Dispersant dose at t = {dose.stamp:.0f} s over the slick')
    fig.tight_layout()
    return fig


def fig_dose(dose: Field, oil: Field, workspace: np.ndarray, path: Path) -> None:
    _save(dose_figure(dose, oil, workspace), path)


BUDGET_FATES = (('surface', 'surface (on the grid)', '#1f3b73'),
                ('left_grid', 'surface, off the grid', '#7f8fb3'),
                ('dispersed_treated', 'dispersed by treatment', '#2ca02c'),
                ('dispersed_natural', 'dispersed naturally', '#98df8a'),
                ('evaporated', 'evaporated', '#ff7f0e'),
                ('stranded', 'stranded', '#8c564b'),
                ('biodegraded', 'biodegraded', '#e377c2'))
SWARM = 'UAV swarm'
# The cleaning comparison's aircraft (summary.json aircraft_sorties), named for what it is.
SORTIES = 'aircraft: full-hopper sorties every turnaround'


def budget_figure(swarm: Sequence, aircraft: Sequence | None):
    """Issue 29: the oil budget by fate over time [t], stacked as OpenDrift's plot_oil_budget
    draws it, for the swarm and for the aircraft's sorties under the same OpenOil run and
    forcing; both sampled at the same instants (the spill model's density period)."""
    runs = [(SWARM, swarm)] + ([(SORTIES, aircraft)] if aircraft else [])
    fig, axes = plt.subplots(1, len(runs), figsize=(6.2 * len(runs), 4.6), sharey=True)
    for ax, (name, series) in zip(np.atleast_1d(axes), runs):
        pts = [(t, c.budget_kg) for t, c in series if c.budget_kg is not None]
        t = np.array([p[0] for p in pts])
        parts = [np.array([p[1][k] for p in pts]) / 1e3 for k, _, _ in BUDGET_FATES]
        ax.stackplot(t, *parts, labels=[lab for _, lab, _ in BUDGET_FATES],
                     colors=[c for _, _, c in BUDGET_FATES])
        ax.plot(t, np.array([p[1]['released'] for p in pts]) / 1e3, 'k--', lw=1,
                label='released', gid='released')
        ax.set_xlabel('t [s]')
        ax.set_title(f'Oil budget: {name}', fontsize=10)
    np.atleast_1d(axes)[0].set_ylabel('oil mass [t]')
    np.atleast_1d(axes)[-1].legend(fontsize=7, loc='lower left')
    fig.tight_layout()
    return fig


def fig_budget(swarm: Sequence, aircraft: Sequence | None, path: Path) -> None:
    _save(budget_figure(swarm, aircraft), path)


def cleaning_figure(swarm: Sequence, aircraft: Sequence | None, final: Field | None,
                    workspace: np.ndarray):
    """Issue 15: oil not yet dispersed (released - dispersed) over time [m^3], the swarm
    (gid 'swarm') against the aircraft's full-hopper sorties ('aircraft'), sampled at the same
    instants, and the remaining surface oil at the end (the treated slick)."""
    fig, axes = plt.subplots(1, 2 if final is not None else 1, figsize=(11, 4.6))
    ax = np.atleast_1d(axes)[0]
    t = np.array([s for s, _ in swarm])
    ax.plot(t, [c.released - c.dispersed for _, c in swarm], 'b-', label=SWARM, gid='swarm')
    if aircraft:
        ta = np.array([s for s, _ in aircraft])
        ax.plot(ta, [c.released - c.dispersed for _, c in aircraft], 'r-', label=SORTIES,
                gid='aircraft')
    released = swarm[0][1].released if swarm else 0.0
    for frac, style in ((0.5, ':'), (0.1, '--')):
        ax.axhline(frac * released, color='grey', ls=style, lw=0.8,
                   label=f'{100 * (1 - frac):.0f} % dispersed')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('oil not dispersed [m$^3$]')
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=8)
    ax.set_title('Treatment of the spill')
    if final is not None:
        ax2 = np.atleast_1d(axes)[1]
        _density(ax2, final, workspace)
        ax2.set_title(f'Remaining surface oil at t = {final.stamp:.0f} s')
    fig.tight_layout()
    return fig


def fig_cleaning(swarm: Sequence, aircraft: Sequence | None, final: Field | None,
                 workspace: np.ndarray, path: Path) -> None:
    _save(cleaning_figure(swarm, aircraft, final, workspace), path)


def sensing_figure(series: Sequence, first_detection_s: float | None, knowledge: str):
    """The beliefs' slick IoU and thickness RMSE [um] over time, the agents' mean (summary.json's
    sensing.belief_series), with the first true detection; the Figure (tests read its lines)."""
    t = np.array([r[0] for r in series], float)
    iou = np.array([np.nan if r[1] is None else r[1] for r in series], float)
    rmse = np.array([np.nan if r[2] is None else 1e6 * r[2] for r in series], float)
    fig, (a, b) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    a.plot(t, iou, label='belief IoU (mean over agents)')
    a.set_ylim(0.0, 1.05)
    a.set_ylabel('slick IoU [1]')
    b.plot(t, rmse, color='tab:red', label='belief RMSE over the true slick')
    b.set_ylabel('RMSE [um]')
    b.set_xlabel('t [s]')
    for ax in (a, b):
        if first_detection_s is not None:
            ax.axvline(first_detection_s, color='k', ls=':', lw=0.8, label='first detection')
        ax.legend(fontsize=7)
    a.set_title(f'What the swarm knew of the oil (knowledge: {knowledge})')
    fig.tight_layout()
    return fig


def fig_sensing(series: Sequence, first_detection_s: float | None, knowledge: str,
                path: Path) -> None:
    fig = sensing_figure(series, first_detection_s, knowledge)
    fig.savefig(path, dpi=110)
    plt.close(fig)
