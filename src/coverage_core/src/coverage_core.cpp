// The coverage core: Voronoi / r-limited / buffered cells by half-plane clipping, and the mass,
// first and second moments of a piecewise-constant density over a polygon: the cells, the cost
// H_i and the centroid C_Vi of eqs. 6-7 of "Coverage Control of Multi-Robot System for Dynamic
// Cleaning of Oil Spills". One implementation, called by the agents, the world and the
// reference simulator through coverage_core.voronoi, coverage_core.integrals and sim_world.dispersant.
//
// The algorithms are those the Python modules document: the cell clips the workspace (or the
// range disk clipped to it) by each neighbour's bisector, nearest first, and stops once a
// bisector lies beyond the cell's farthest vertex; the grid weights are the exact area fraction
// of each grid cell inside the polygon from Green's theorem, edge piece by row.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace py = pybind11;

namespace {

constexpr int kWorkspaceEdge = -1;
constexpr int kRangeEdge = -2;
constexpr int kDiskSides = 64;
constexpr double kCoincident = 1e-12;  // [m] generators closer than this are one point
constexpr double kJitter = 1e-9;       // [m] id-dependent displacement of every generator
const double kGolden = M_PI * (3.0 - std::sqrt(5.0));
// disc_footprint visits every sub-sample of the disc's window: 2e8 (about a second) at most.
// The paper's disc (0.27 m at 0.1 m/cell) is 36 x 36 samples; a 30 m disc at 1 m/cell 60^2.
constexpr double kMaxFootprintSamples = 2e8;

struct Poly {
  std::vector<double> x, y;
  std::vector<int64_t> label;  // edge k runs vertex k -> k + 1
  size_t size() const { return x.size(); }
};

// Keep the part of a convex polygon with nx x + ny y <= offset; the new edge gets label.
void clip_half_plane(Poly& p, double nx, double ny, double offset, int64_t label) {
  const size_t m = p.size();
  if (m == 0) return;
  std::vector<double> d(m);
  double dmax = -INFINITY;
  for (size_t k = 0; k < m; ++k) {
    d[k] = nx * p.x[k] + ny * p.y[k] - offset;
    dmax = std::max(dmax, d[k]);
  }
  if (dmax <= 0.0) return;  // the line misses the polygon
  Poly out;
  out.x.reserve(m + 2);
  out.y.reserve(m + 2);
  out.label.reserve(m + 2);
  for (size_t k = 0; k < m; ++k) {
    const size_t n = (k + 1) % m;
    const double x0 = p.x[k], y0 = p.y[k], x1 = p.x[n], y1 = p.y[n];
    const double d0 = d[k], d1 = d[n];
    if (d0 <= 0.0) {
      out.x.push_back(x0);
      out.y.push_back(y0);
      out.label.push_back(p.label[k]);
      if (d1 > 0.0) {  // leaving: the clip line starts here
        const double s = d0 / (d0 - d1);
        out.x.push_back(x0 + s * (x1 - x0));
        out.y.push_back(y0 + s * (y1 - y0));
        out.label.push_back(label);
      }
    } else if (d1 <= 0.0) {  // entering: a point on the clip line, then the kept edge part
      const double s = d0 / (d0 - d1);
      out.x.push_back(x0 + s * (x1 - x0));
      out.y.push_back(y0 + s * (y1 - y0));
      out.label.push_back(p.label[k]);
    }
  }
  // Drop zero-length edges so labels describe real boundary pieces.
  if (out.size() >= 2) {
    Poly keep;
    const size_t n = out.size();
    for (size_t k = 0; k < n; ++k) {
      const size_t j = (k + 1) % n;
      if (std::abs(out.x[k] - out.x[j]) + std::abs(out.y[k] - out.y[j]) > 1e-14) {
        keep.x.push_back(out.x[k]);
        keep.y.push_back(out.y[k]);
        keep.label.push_back(out.label[k]);
      }
    }
    out = std::move(keep);
  }
  p = std::move(out);
}

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IdArray = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;

// The core trusts no caller: a message or a future caller reaches it past the wrappers.
void require_finite(double v, const char* what) {
  if (!std::isfinite(v)) throw std::invalid_argument(std::string(what) + " must be finite");
}

// An (M, 2) array of finite values (M may be 0); what names it in the error.
void require_points(const Array& v, const char* what) {
  if (v.ndim() != 2 || (v.shape(0) > 0 && v.shape(1) != 2))
    throw std::invalid_argument(std::string(what) + " must be an (M, 2) array");
  const double* d = v.data();
  for (py::ssize_t k = 0; k < 2 * v.shape(0); ++k)
    if (!std::isfinite(d[k]))
      throw std::invalid_argument(std::string(what) + " must be finite (NaN or inf at row " +
                                  std::to_string(k / 2) + ")");
}

// floor(v) as an index clamped to [lo, hi], clamped in double before the cast (a cast of a
// double outside the integer's range is undefined behaviour).
long clamped_floor(double v, long lo, long hi) {
  if (std::isnan(v)) throw std::invalid_argument("an index of NaN");
  return static_cast<long>(std::clamp(std::floor(v), static_cast<double>(lo),
                                      static_cast<double>(hi)));
}

Poly from_vertices(const Array& v, int64_t label) {
  require_points(v, "vertices");
  Poly p;
  auto a = v.unchecked<2>();
  for (py::ssize_t k = 0; k < v.shape(0); ++k) {
    p.x.push_back(a(k, 0));
    p.y.push_back(a(k, 1));
    p.label.push_back(label);
  }
  return p;
}

py::tuple to_python(const Poly& p) {
  Array v({static_cast<py::ssize_t>(p.size()), static_cast<py::ssize_t>(2)});
  auto a = v.mutable_unchecked<2>();
  for (size_t k = 0; k < p.size(); ++k) {
    a(k, 0) = p.x[k];
    a(k, 1) = p.y[k];
  }
  return py::make_tuple(v, py::cast(p.label));
}

std::pair<double, double> generator(int64_t id, double x, double y) {
  const double phi = kGolden * static_cast<double>(id);
  return {x + kJitter * std::cos(phi), y + kJitter * std::sin(phi)};
}

// The range disk (a regular kDiskSides-gon inscribed in it) clipped to the convex CCW workspace.
Poly disk_in_workspace(double cx, double cy, double radius, const Poly& ws) {
  Poly p;
  for (int k = 0; k < kDiskSides; ++k) {
    const double a = 2.0 * M_PI * k / kDiskSides;
    p.x.push_back(cx + radius * std::cos(a));
    p.y.push_back(cy + radius * std::sin(a));
    p.label.push_back(kRangeEdge);
  }
  const size_t m = ws.size();
  for (size_t k = 0; k < m; ++k) {
    const double ax = ws.x[k], ay = ws.y[k], bx = ws.x[(k + 1) % m], by = ws.y[(k + 1) % m];
    const double nx = by - ay, ny = ax - bx;  // outward normal of a CCW edge
    clip_half_plane(p, nx, ny, nx * ax + ny * ay, kWorkspaceEdge);
  }
  return p;
}

double reach2(const Poly& p, double px, double py) {
  double r = 0.0;
  for (size_t k = 0; k < p.size(); ++k)
    r = std::max(r, (p.x[k] - px) * (p.x[k] - px) + (p.y[k] - py) * (p.y[k] - py));
  return r;
}

// Cell V_i of agent_id at position among the neighbours (ids, positions), in the convex CCW
// workspace; radius > 0: the r-limited cell within the disk of that radius (Cortes, Martinez and
// Bullo 2005). Returns (vertices (V, 2), edge labels: a neighbour's id, -1 workspace, -2 range).
py::tuple voronoi_cell(int64_t agent_id, double x, double y, const IdArray& ids,
                       const Array& positions, const Array& workspace, double radius) {
  if (positions.ndim() != 2 || positions.shape(0) != ids.size() ||
      (positions.shape(0) > 0 && positions.shape(1) != 2))
    throw std::invalid_argument("positions must be (K, 2) with one row per id");
  require_points(positions, "positions");
  require_finite(x, "the agent's x");
  require_finite(y, "the agent's y");
  if (std::isnan(radius)) throw std::invalid_argument("radius must not be NaN");
  const auto [px, py] = generator(agent_id, x, y);
  Poly ws = from_vertices(workspace, kWorkspaceEdge);
  Poly cell = radius > 0.0 ? disk_in_workspace(x, y, radius, ws) : ws;
  struct Gen { double d2; int64_t id; double qx, qy; };
  std::vector<Gen> gens;
  auto id = ids.unchecked<1>();
  auto q = positions.unchecked<2>();
  gens.reserve(ids.size());
  for (py::ssize_t k = 0; k < ids.size(); ++k) {
    if (id(k) == agent_id) continue;
    const auto [qx, qy] = generator(id(k), q(k, 0), q(k, 1));
    gens.push_back({(qx - px) * (qx - px) + (qy - py) * (qy - py), id(k), qx, qy});
  }
  std::sort(gens.begin(), gens.end(), [](const Gen& a, const Gen& b) {
    return a.d2 < b.d2 || (a.d2 == b.d2 && a.id < b.id);
  });
  for (const Gen& g : gens) {
    if (cell.size() == 0) break;
    if (g.d2 > 4.0 * reach2(cell, px, py) * (1.0 + 1e-12)) break;  // beyond the cell
    double nx, ny, offset;
    if (g.d2 <= kCoincident * kCoincident) {  // split along a line set by the ids alone
      const int64_t lo = std::min(agent_id, g.id), hi = std::max(agent_id, g.id);
      const double phi = kGolden * static_cast<double>(lo * 7919 + hi);
      const double sign = agent_id < g.id ? 1.0 : -1.0;
      nx = sign * std::cos(phi);
      ny = sign * std::sin(phi);
      offset = nx * px + ny * py;
    } else {
      nx = g.qx - px;
      ny = g.qy - py;
      offset = nx * 0.5 * (px + g.qx) + ny * 0.5 * (py + g.qy);
    }
    clip_half_plane(cell, nx, ny, offset, g.id);
  }
  return to_python(cell);
}

// V_i with every bisector retracted toward own by margin (the buffered Voronoi cell of Zhou,
// Wang, Bandyopadhyay and Schwager, IEEE RA-L 2017, eq. 3). Returns its vertices (V, 2).
Array buffered_cell(const Array& vertices, const IdArray& labels, double x, double y,
                    const IdArray& ids, const Array& positions, int64_t agent_id,
                    double margin) {
  Poly cell = from_vertices(vertices, kWorkspaceEdge);
  if (labels.ndim() != 1 || static_cast<size_t>(labels.size()) != cell.size())
    throw std::invalid_argument("one label per vertex");
  if (ids.ndim() != 1 || positions.ndim() != 2 || positions.shape(0) != ids.size() ||
      (positions.shape(0) > 0 && positions.shape(1) != 2))
    throw std::invalid_argument("positions must be (K, 2) with one row per id");
  require_points(positions, "positions");
  require_finite(x, "the agent's x");
  require_finite(y, "the agent's y");
  require_finite(margin, "margin");
  auto lab = labels.unchecked<1>();
  for (size_t k = 0; k < cell.size(); ++k) cell.label[k] = lab(k);
  struct Gen { double d; int64_t id; double qx, qy; };
  std::vector<Gen> gens;
  auto id = ids.unchecked<1>();
  auto q = positions.unchecked<2>();
  for (py::ssize_t k = 0; k < ids.size(); ++k) {
    if (id(k) == agent_id) continue;
    gens.push_back({std::hypot(q(k, 0) - x, q(k, 1) - y), id(k), q(k, 0), q(k, 1)});
  }
  std::sort(gens.begin(), gens.end(), [](const Gen& a, const Gen& b) {
    return a.d < b.d || (a.d == b.d && a.id < b.id);
  });
  for (const Gen& g : gens) {
    if (cell.size() == 0) break;
    if (0.5 * g.d - margin > std::sqrt(reach2(cell, x, y))) break;
    if (g.d <= kCoincident) continue;  // the Voronoi tie-break already split them
    const double nx = (g.qx - x) / g.d, ny = (g.qy - y) / g.d;
    const double offset = nx * 0.5 * (x + g.qx) + ny * 0.5 * (y + g.qy) - margin;
    clip_half_plane(cell, nx, ny, offset, g.id);
  }
  return std::get<0>(to_python(cell).cast<std::tuple<Array, py::object>>());
}

// G(u) = integral from 0 to u of clamp(s, 0, 1) ds.
inline double ramp(double u) {
  const double uc = std::clamp(u, 0.0, 1.0);
  return 0.5 * uc * uc + std::max(u - 1.0, 0.0);
}

struct Weights {
  int r0 = 0, c0 = 0, nr = 0, nc = 0;
  std::vector<double> w;  // (nr, nc), row major
};

// W[r, c] = fraction of grid cell (r0 + r, c0 + c) inside the CCW polygon (grid units: cell
// (r, c) spans [c, c + 1) x [r, r + 1)), over the polygon's bounding box clipped to the grid.
Weights coverage_weights(const std::vector<double>& gx, const std::vector<double>& gy,
                         int width, int height) {
  Weights out;
  const size_t m = gx.size();
  const auto [xmin, xmax] = std::minmax_element(gx.begin(), gx.end());
  const auto [ymin, ymax] = std::minmax_element(gy.begin(), gy.end());
  // Clamped in double, then cast: vertices far off the grid are legal, undefined casts not.
  const int c0 = static_cast<int>(clamped_floor(*xmin, 0, width));
  const int c1 = static_cast<int>(std::clamp(std::ceil(*xmax), 0.0, static_cast<double>(width)));
  const int r0 = static_cast<int>(clamped_floor(*ymin, 0, height));
  const int r1 = static_cast<int>(std::clamp(std::ceil(*ymax), 0.0, static_cast<double>(height)));
  if (c1 <= c0 || r1 <= r0) return out;
  const int nr = r1 - r0, nc = c1 - c0;
  out.r0 = r0; out.c0 = c0; out.nr = nr; out.nc = nc;
  // full[r][c]: the signed heights of pieces above row r (a difference array over rows).
  std::vector<double> diff(static_cast<size_t>(nr + 1) * nc, 0.0);
  std::vector<double> part(static_cast<size_t>(nr) * nc, 0.0);
  for (size_t k = 0; k < m; ++k) {
    const double xa = gx[k], ya = gy[k], xb = gx[(k + 1) % m], yb = gy[(k + 1) % m];
    if (xa == xb) continue;
    const double lo = std::min(xa, xb), hi = std::max(xa, xb);
    const double slope = (yb - ya) / (xb - xa);
    const double sgn = xb > xa ? -1.0 : 1.0;  // + on the upper boundary (running -x)
    const int first = static_cast<int>(clamped_floor(lo, c0, c1 - 1));
    const int last = static_cast<int>(
        std::clamp(std::ceil(hi) - 1.0, static_cast<double>(c0), static_cast<double>(c1 - 1)));
    for (int col = first; col <= last; ++col) {
      const double xs = std::max(lo, static_cast<double>(col));
      const double xe = std::min(hi, static_cast<double>(col + 1));
      if (!(xe > xs)) continue;
      const double ys = ya + slope * (xs - xa), ye = ya + slope * (xe - xa);
      const double a = sgn * (xe - xs);
      const double lo_y = std::min(ys, ye), hi_y = std::max(ys, ye);
      const int lc = col - c0;
      // Rows wholly below the piece get its full height a.
      const int top = static_cast<int>(clamped_floor(lo_y, r0, r1)) - r0;
      diff[lc] += a;
      diff[static_cast<size_t>(top) * nc + lc] -= a;
      // Rows it passes through get the exact mean of clamp(y - row, 0, 1) along it.
      // Only rows r0 .. r1 - 1 are visited: clamping to one beyond changes no loop bound.
      const int p_lo = static_cast<int>(clamped_floor(lo_y, r0 - 1, r1 + 1));
      const int p_hi = std::max(static_cast<int>(std::clamp(std::ceil(hi_y),
                                                            static_cast<double>(r0 - 1),
                                                            static_cast<double>(r1 + 1))),
                                p_lo);
      for (int row = std::max(p_lo, r0); row < std::min(p_hi, r1); ++row) {
        const double us = ys - row, ue = ye - row, dy = ue - us;
        const double mean = std::abs(dy) < 1e-12 ? std::clamp(0.5 * (us + ue), 0.0, 1.0)
                                                 : (ramp(ue) - ramp(us)) / dy;
        part[static_cast<size_t>(row - r0) * nc + lc] += a * mean;
      }
    }
  }
  out.w.assign(static_cast<size_t>(nr) * nc, 0.0);
  std::vector<double> run(nc, 0.0);
  for (int r = 0; r < nr; ++r)
    for (int c = 0; c < nc; ++c) {
      run[c] += diff[static_cast<size_t>(r) * nc + c];
      out.w[static_cast<size_t>(r) * nc + c] =
          std::clamp(run[c] + part[static_cast<size_t>(r) * nc + c], 0.0, 1.0);
    }
  return out;
}

void grid_units(const Array& vertices, double ox, double oy, double h, std::vector<double>& gx,
                std::vector<double>& gy) {
  require_points(vertices, "vertices");
  require_finite(ox, "origin_x");
  require_finite(oy, "origin_y");
  if (!(h > 0.0) || !std::isfinite(h)) throw std::invalid_argument("resolution must be > 0");
  auto v = vertices.unchecked<2>();
  for (py::ssize_t k = 0; k < vertices.shape(0); ++k) {
    gx.push_back((v(k, 0) - ox) / h);
    gy.push_back((v(k, 1) - oy) / h);
  }
}

// (row0, col0, W) of coverage_weights, for the tests and the tools.
py::tuple py_coverage_weights(const Array& vertices, double ox, double oy, double h, int width,
                              int height) {
  if (width < 0 || height < 0) throw std::invalid_argument("grid size must be >= 0");
  std::vector<double> gx, gy;
  grid_units(vertices, ox, oy, h, gx, gy);
  if (gx.size() < 3)
    return py::make_tuple(0, 0, Array(std::vector<py::ssize_t>{0, 0}));
  Weights w = coverage_weights(gx, gy, width, height);
  Array out(std::vector<py::ssize_t>{w.nr, w.nc});
  std::copy(w.w.begin(), w.w.end(), out.mutable_data());
  return py::make_tuple(w.r0, w.c0, out);
}

// (mass, first_x, first_y, second, geometric centroid x, y) of the density data (H, W) on the
// grid (origin, resolution h) over the CCW polygon: eqs. 6-7's moments [unit m^2, m^3, m^4].
py::tuple cell_moments(const Array& vertices, double ox, double oy, double h,
                       const Array& data) {
  if (data.ndim() != 2) throw std::invalid_argument("data must be (H, W)");
  require_points(vertices, "vertices");
  const py::ssize_t m = vertices.shape(0);
  auto v = vertices.unchecked<2>();
  double gcx = 0.0, gcy = 0.0;
  if (m < 3) {
    for (py::ssize_t k = 0; k < m; ++k) { gcx += v(k, 0) / m; gcy += v(k, 1) / m; }
    return py::make_tuple(0.0, 0.0, 0.0, 0.0, gcx, gcy);
  }
  double cross_sum = 0.0, sx = 0.0, sy = 0.0;
  for (py::ssize_t k = 0; k < m; ++k) {
    const py::ssize_t n = (k + 1) % m;
    const double c = v(k, 0) * v(n, 1) - v(n, 0) * v(k, 1);
    cross_sum += c;
    sx += (v(k, 0) + v(n, 0)) * c;
    sy += (v(k, 1) + v(n, 1)) * c;
  }
  const double a6 = 3.0 * cross_sum;
  if (std::abs(a6) > 1e-300) {
    gcx = sx / a6;
    gcy = sy / a6;
  } else {
    for (py::ssize_t k = 0; k < m; ++k) { gcx += v(k, 0) / m; gcy += v(k, 1) / m; }
  }
  std::vector<double> gx, gy;
  grid_units(vertices, ox, oy, h, gx, gy);
  const int height = static_cast<int>(data.shape(0)), width = static_cast<int>(data.shape(1));
  Weights w = coverage_weights(gx, gy, width, height);
  if (w.nr == 0) return py::make_tuple(0.0, 0.0, 0.0, 0.0, gcx, gcy);
  auto d = data.unchecked<2>();
  double mass = 0.0, fx = 0.0, fy = 0.0, second = 0.0;
  for (int r = 0; r < w.nr; ++r) {
    const double yc = oy + h * (w.r0 + r + 0.5);
    double row = 0.0, row_x = 0.0, row_xx = 0.0;
    for (int c = 0; c < w.nc; ++c) {
      const double xc = ox + h * (w.c0 + c + 0.5);
      const double mc = w.w[static_cast<size_t>(r) * w.nc + c] * d(w.r0 + r, w.c0 + c);
      row += mc;
      row_x += mc * xc;
      row_xx += mc * xc * xc;
    }
    mass += row;
    fx += row_x;
    fy += row * yc;
    second += row_xx + row * yc * yc;
  }
  const double area = h * h;
  return py::make_tuple(mass * area, fx * area, fy * area, second * area, gcx, gcy);
}

// Share of a uniform disc (centre, radius [m]) landing in each grid cell, by s x s sub-cell
// samples per cell (s such that the disc is at least 32 samples across, at most 64 per cell);
// the weights sum to the sampled on-grid share, so a disc inside the grid deposits all of its
// volume. Returns (row0, col0, weights (rows, cols)) clipped to the grid.
py::tuple disc_footprint(double ox, double oy, double res, int width, int height, double cx,
                         double cy, double radius, int max_subsamples) {
  if (!(res > 0.0) || !(radius > 0.0) || width < 1 || height < 1 || max_subsamples < 1)
    throw std::invalid_argument("disc_footprint: resolution, radius, grid size > 0");
  for (double v : {ox, oy, res, cx, cy, radius}) require_finite(v, "disc_footprint's input");
  const int s = static_cast<int>(std::clamp(std::ceil(32.0 * res / (2.0 * radius)), 1.0,
                                            static_cast<double>(max_subsamples)));
  // The disc's window in cells, in double first: a centre far off the grid or a tiny
  // resolution must not reach an undefined cast.
  const double fc0 = std::floor((cx - radius - ox) / res), fc1 = std::floor((cx + radius - ox) / res);
  const double fr0 = std::floor((cy - radius - oy) / res), fr1 = std::floor((cy + radius - oy) / res);
  if (fc1 < 0.0 || fr1 < 0.0 || fc0 > width - 1.0 || fr0 > height - 1.0)  // wholly off the grid
    return py::make_tuple(0, 0, Array(std::vector<py::ssize_t>{0, 0}));
  // Every sample of the window is visited (the total normalises the weights, so that a disc
  // partly off the grid lands its on-grid share); refuse a window too big to visit.
  const double samples = (fr1 - fr0 + 1.0) * (fc1 - fc0 + 1.0) * s * s;
  if (!(samples <= kMaxFootprintSamples))
    throw std::invalid_argument(
        "disc_footprint: the disc spans " + std::to_string(fr1 - fr0 + 1.0) + " x " +
        std::to_string(fc1 - fc0 + 1.0) + " cells of " + std::to_string(res) +
        " m: too fine a grid for a disc of radius " + std::to_string(radius) + " m");
  const long c0 = static_cast<long>(fc0), c1 = static_cast<long>(fc1);
  const long r0 = static_cast<long>(fr0), r1 = static_cast<long>(fr1);
  const long nr = r1 - r0 + 1, nc = c1 - c0 + 1;
  // Counts are kept for the cells on the grid only: the buffer is the clipped window.
  const long lo_r = std::max(r0, 0L), hi_r = std::min(r1, static_cast<long>(height) - 1);
  const long lo_c = std::max(c0, 0L), hi_c = std::min(c1, static_cast<long>(width) - 1);
  const bool on_grid = lo_r <= hi_r && lo_c <= hi_c;
  const long kr = on_grid ? hi_r - lo_r + 1 : 0, kc = on_grid ? hi_c - lo_c + 1 : 0;
  std::vector<double> counts(static_cast<size_t>(kr) * static_cast<size_t>(kc), 0.0);
  std::vector<double> sub(s);
  for (int k = 0; k < s; ++k) sub[k] = (k + 0.5) / s;
  const double r2 = radius * radius;
  double total = 0.0;
  for (long r = 0; r < nr; ++r) {
    const long gr = r0 + r;
    const bool row_on = on_grid && gr >= lo_r && gr <= hi_r;
    for (int i = 0; i < s; ++i) {
      const double y = oy + (static_cast<double>(gr) + sub[i]) * res;
      const double dy2 = (y - cy) * (y - cy);
      if (dy2 > r2) continue;
      for (long c = 0; c < nc; ++c) {
        int in = 0;
        for (int j = 0; j < s; ++j) {
          const double x = ox + (static_cast<double>(c0 + c) + sub[j]) * res;
          in += (x - cx) * (x - cx) + dy2 <= r2;
        }
        const long gc = c0 + c;
        if (row_on && gc >= lo_c && gc <= hi_c)
          counts[static_cast<size_t>(gr - lo_r) * kc + (gc - lo_c)] += in;
        total += in;
      }
    }
  }
  if (total == 0.0) {  // the whole disc lies within one cell's sampling gap: its centre's cell
    const long rr = r0 + std::min(std::max(clamped_floor((cy - oy) / res, r0, r1) - r0, 0L),
                                  nr - 1);
    const long cc = c0 + std::min(std::max(clamped_floor((cx - ox) / res, c0, c1) - c0, 0L),
                                  nc - 1);
    if (on_grid && rr >= lo_r && rr <= hi_r && cc >= lo_c && cc <= hi_c)
      counts[static_cast<size_t>(rr - lo_r) * kc + (cc - lo_c)] = 1.0;
    total = 1.0;
  }
  if (!on_grid) return py::make_tuple(0, 0, Array(std::vector<py::ssize_t>{0, 0}));
  Array w(std::vector<py::ssize_t>{kr, kc});
  auto a = w.mutable_unchecked<2>();
  for (long r = 0; r < kr; ++r)
    for (long c = 0; c < kc; ++c)
      a(r, c) = counts[static_cast<size_t>(r) * kc + c] / total;
  return py::make_tuple(lo_r, lo_c, w);
}

// Cloud-in-cell (surface_oil.py): the four cell centres nearest a point (flat index
// row * width + col, -1 off the grid) and its bilinear share of each, in the arithmetic order
// numpy used, so that the rendering is the same to the bit.
void cic_point(double x, double y, double ox, double oy, double res, long width, long height,
               int64_t* cells, double* w) {
  const double gx = (x - ox) / res - 0.5, gy = (y - oy) / res - 0.5;
  if (!std::isfinite(gx) || !std::isfinite(gy))
    throw std::invalid_argument("cic: a point or the grid is not finite");
  const double fc = std::floor(gx), fr = std::floor(gy);
  const double fx = gx - fc, fy = gy - fr;
  // Clamped before the cast: anything beyond one cell off the grid is off it either way.
  const long c0 = static_cast<long>(std::clamp(fc, -2.0, static_cast<double>(width) + 1.0));
  const long r0 = static_cast<long>(std::clamp(fr, -2.0, static_cast<double>(height) + 1.0));
  const double ws[4] = {(1.0 - fy) * (1.0 - fx), (1.0 - fy) * fx, fy * (1.0 - fx), fy * fx};
  static const long dr[4] = {0, 0, 1, 1}, dc[4] = {0, 1, 0, 1};
  for (int k = 0; k < 4; ++k) {
    const long r = r0 + dr[k], c = c0 + dc[k];
    cells[k] = (r >= 0 && r < height && c >= 0 && c < width) ? r * width + c : -1;
    w[k] = ws[k];
  }
}

void require_grid(double res, long width, long height) {
  if (!(res > 0.0) || !std::isfinite(res) || width <= 0 || height <= 0)
    throw std::invalid_argument("the grid needs a finite resolution > 0 and width, height > 0");
}

// (cells (P, 4), weights (P, 4)) of points (x, y) [m, map].
py::tuple cic_weights(double ox, double oy, double res, long width, long height, const Array& x,
                      const Array& y) {
  require_grid(res, width, height);
  if (x.ndim() != 1 || y.ndim() != 1 || x.shape(0) != y.shape(0))
    throw std::invalid_argument("cic_weights: x and y must be 1-D arrays of one length");
  const py::ssize_t n = x.shape(0);
  IdArray cells(std::vector<py::ssize_t>{n, 4});
  Array w(std::vector<py::ssize_t>{n, 4});
  int64_t* c = cells.mutable_data();
  double* wd = w.mutable_data();
  const double *xd = x.data(), *yd = y.data();
  for (py::ssize_t p = 0; p < n; ++p) cic_point(xd[p], yd[p], ox, oy, res, width, height,
                                                c + 4 * p, wd + 4 * p);
  return py::make_tuple(cells, w);
}

// A slick's m x m points in its own frame (u along the heading, v across, each in
// [-half, half] standard deviations), placed in the map and shared among cells, written into
// cells and weights (m^2, 4): surface_oil.SurfaceOil._place, rows v, columns u. The caller's
// arrays are reused from one rendering to the next: at the paper's 2.6e6 points, fresh ones
// cost more in page faults than the arithmetic.
void slick_cloud(py::array_t<int64_t> cells, py::array_t<double> w, long m, double half,
                 double cx, double cy, double cos_h, double sin_h, double sigma_major,
                 double sigma_minor, double ox, double oy, double res, long width, long height) {
  require_grid(res, width, height);
  if (m <= 0 || m > 100000) throw std::invalid_argument("slick_cloud: m must be in [1, 1e5]");
  const py::ssize_t n = static_cast<py::ssize_t>(m) * m;
  const auto fits = [n](const py::array& a) {
    return a.ndim() == 2 && a.shape(0) == n && a.shape(1) == 4 &&
           (a.flags() & py::array::c_style) && a.writeable();
  };
  if (!fits(cells) || !fits(w))
    throw std::invalid_argument("slick_cloud: cells (int64) and weights (float64) must be "
                                "writable C-contiguous (m^2, 4) arrays");
  const double step = 2.0 * half / static_cast<double>(m);
  std::vector<double> sub(m);
  for (long k = 0; k < m; ++k) sub[k] = -half + (static_cast<double>(k) + 0.5) * step;
  int64_t* c = cells.mutable_data();
  double* wd = w.mutable_data();
  for (long r = 0; r < m; ++r) {
    const double b = sub[r] * sigma_minor;
    for (long col = 0; col < m; ++col) {
      const double a = sub[col] * sigma_major;
      const double x = cx + cos_h * a - sin_h * b;
      const double y = cy + sin_h * a + cos_h * b;
      const py::ssize_t p = static_cast<py::ssize_t>(r) * m + col;
      cic_point(x, y, ox, oy, res, width, height, c + 4 * p, wd + 4 * p);
    }
  }
}

// (oil per grid cell (size,), mass off the grid): each point's mass shared by its weights,
// summed cell by cell in point order (numpy's bincount), and what falls off the grid.
py::tuple cloud_mass(const IdArray& cells, const Array& weights, const Array& point_mass,
                     long size) {
  if (cells.ndim() != 2 || cells.shape(1) != 4 || weights.ndim() != 2 ||
      weights.shape(0) != cells.shape(0) || weights.shape(1) != 4 || point_mass.ndim() != 1 ||
      point_mass.shape(0) != cells.shape(0) || size <= 0)
    throw std::invalid_argument("cloud_mass: cells and weights (P, 4), point_mass (P,), size > 0");
  Array oil(std::vector<py::ssize_t>{size});
  double* o = oil.mutable_data();
  std::fill(o, o + size, 0.0);
  const int64_t* c = cells.data();
  const double *w = weights.data(), *pm = point_mass.data();
  double left = 0.0;
  for (py::ssize_t p = 0; p < cells.shape(0); ++p)
    for (int k = 0; k < 4; ++k) {
      const int64_t cell = c[4 * p + k];
      const double share = pm[p] * w[4 * p + k];
      if (cell < 0) {
        left += share;
      } else if (cell < size) {
        o[cell] += share;
      } else {
        throw std::invalid_argument("cloud_mass: a cell index beyond size");
      }
    }
  return py::make_tuple(oil, left);
}

// Each point's share of its mass that dispersant removes: sum_k rho[cells_k] w_k over its four
// cells (an off-grid cell, -1, loses nothing), SurfaceOil.apply's
// (append(rho, 0)[cells] * weights).sum(axis=1), added left to right as numpy adds a row.
Array point_share_lost(const Array& rho, const IdArray& cells, const Array& weights) {
  if (cells.ndim() != 2 || cells.shape(1) != 4 || weights.ndim() != 2 ||
      weights.shape(0) != cells.shape(0) || weights.shape(1) != 4 || rho.ndim() != 1)
    throw std::invalid_argument("point_share_lost: cells and weights (P, 4), rho (cells,)");
  const py::ssize_t points = cells.shape(0), size = rho.shape(0);
  Array out(std::vector<py::ssize_t>{points});
  double* o = out.mutable_data();
  const int64_t* c = cells.data();
  const double *w = weights.data(), *r = rho.data();
  for (py::ssize_t p = 0; p < points; ++p) {
    double term[4];
    for (int k = 0; k < 4; ++k) {
      const int64_t cell = c[4 * p + k];
      if (cell >= size || cell < -1)
        throw std::invalid_argument("point_share_lost: a cell index beyond rho");
      term[k] = (cell < 0 ? 0.0 : r[cell]) * w[4 * p + k];
    }
    double acc = term[0];
    acc += term[1];
    acc += term[2];
    acc += term[3];
    o[p] = acc;
  }
  return out;
}

// The point itself if inside the convex CCW polygon (V, 2), else the nearest boundary point:
// voronoi.closest_point_in_polygon, the same operations in the same order.
py::tuple closest_point_in_polygon(double px, double py, const Array& polygon) {
  if (polygon.ndim() != 2 || polygon.shape(1) != 2) {
    throw std::invalid_argument("closest_point_in_polygon: polygon must be (V, 2)");
  }
  const py::ssize_t m = polygon.shape(0);
  const double* v = polygon.data();
  bool inside = true;
  for (py::ssize_t k = 0; k < m && inside; ++k) {
    const double ax = v[2 * k], ay = v[2 * k + 1];
    const py::ssize_t n = (k + 1) % m;
    const double ex = v[2 * n] - ax, ey = v[2 * n + 1] - ay;
    inside = !(ex * (py - ay) - ey * (px - ax) < 0.0);
  }
  if (inside) {
    return py::make_tuple(px, py);
  }
  double best = std::numeric_limits<double>::infinity(), bx = px, by = py;
  for (py::ssize_t k = 0; k < m; ++k) {
    const double ax = v[2 * k], ay = v[2 * k + 1];
    const py::ssize_t n = (k + 1) % m;
    const double ex = v[2 * n] - ax, ey = v[2 * n + 1] - ay;
    const double s = std::min(1.0, std::max(0.0, ((px - ax) * ex + (py - ay) * ey) /
                                                     (ex * ex + ey * ey)));
    const double cx = ax + s * ex, cy = ay + s * ey;
    const double d = (cx - px) * (cx - px) + (cy - py) * (cy - py);
    if (d < best) {
      best = d;
      bx = cx;
      by = cy;
    }
  }
  return py::make_tuple(bx, by);
}

}  // namespace

void register_law(py::module_& mod);  // coverage_law.cpp: the per-step control law
void register_safety(py::module_& mod);  // safety_filter.cpp: the safety filter's rows and QP
void register_belief(py::module_& mod);  // belief_update.cpp: a sensing agent's sample fusion

PYBIND11_MODULE(_coverage_core, mod) {
  mod.doc() = "Coverage geometry and integrals (compiled): cells and their density moments.";
  mod.attr("WORKSPACE_EDGE") = kWorkspaceEdge;
  mod.attr("RANGE_EDGE") = kRangeEdge;
  mod.attr("DISK_SIDES") = kDiskSides;
  mod.attr("JITTER") = kJitter;
  mod.def("voronoi_cell", &voronoi_cell, py::arg("agent_id"), py::arg("x"), py::arg("y"),
          py::arg("ids"), py::arg("positions"), py::arg("workspace"), py::arg("radius"),
          "(vertices (V, 2) [m], edge labels) of the Voronoi (r-limited) cell, eqs. 6-7.");
  mod.def("buffered_cell", &buffered_cell, py::arg("vertices"), py::arg("labels"),
          py::arg("x"), py::arg("y"), py::arg("ids"), py::arg("positions"),
          py::arg("agent_id"), py::arg("margin"),
          "Vertices (V, 2) [m] of the cell with every bisector retracted by margin.");
  mod.def("coverage_weights", &py_coverage_weights, py::arg("vertices"), py::arg("origin_x"),
          py::arg("origin_y"), py::arg("resolution"), py::arg("width"), py::arg("height"),
          "(row0, col0, W): the area fraction of each grid cell inside the polygon.");
  mod.def("disc_footprint", &disc_footprint, py::arg("origin_x"), py::arg("origin_y"),
          py::arg("resolution"), py::arg("width"), py::arg("height"), py::arg("cx"),
          py::arg("cy"), py::arg("radius"), py::arg("max_subsamples"),
          "(row0, col0, weights): the share of a uniform disc landing in each grid cell.");
  mod.def("cell_moments", &cell_moments, py::arg("vertices"), py::arg("origin_x"),
          py::arg("origin_y"), py::arg("resolution"), py::arg("data"),
          "(mass, first_x, first_y, second, centroid_x, centroid_y) over the polygon.");
  mod.def("cic_weights", &cic_weights, py::arg("origin_x"), py::arg("origin_y"),
          py::arg("resolution"), py::arg("width"), py::arg("height"), py::arg("x"), py::arg("y"),
          "(cells (P, 4), weights (P, 4)): cloud-in-cell shares of points among cell centres.");
  mod.def("slick_cloud", &slick_cloud, py::arg("cells"), py::arg("weights"), py::arg("m"),
          py::arg("half"), py::arg("cx"),
          py::arg("cy"), py::arg("cos_h"), py::arg("sin_h"), py::arg("sigma_major"),
          py::arg("sigma_minor"), py::arg("origin_x"), py::arg("origin_y"),
          py::arg("resolution"), py::arg("width"), py::arg("height"),
          "Fill (cells, weights) with a slick's m x m frame points placed in the map.");
  mod.def("cloud_mass", &cloud_mass, py::arg("cells"), py::arg("weights"),
          py::arg("point_mass"), py::arg("size"),
          "(oil per cell, mass off the grid) of points with masses and cloud-in-cell weights.");
  mod.def("point_share_lost", &point_share_lost, py::arg("rho"), py::arg("cells"),
          py::arg("weights"), "Each point's share removed: sum_k rho[cell_k] w_k (off grid: 0).");
  mod.def("closest_point_in_polygon", &closest_point_in_polygon, py::arg("x"), py::arg("y"),
          py::arg("polygon"), "(x, y): the point if inside the convex CCW polygon, else the "
          "nearest point of its boundary [m].");
  register_law(mod);
  register_safety(mod);
  register_belief(mod);
}
