// The safety filter per step, compiled: the barrier rows of every body heard and every workspace
// edge, and the nearest command that meets them within the bound (a QP in the plane, solved by
// its active sets). uav_agent/safety_filter.py holds the derivations (Wang, Ames and Egerstedt,
// "Safety barrier certificates for collisions-free multirobot systems", IEEE T-RO 33(3), 2017,
// eqs. 14 and 17, made robust to beacon age, reaction time, actuator lag and the disturbance)
// and the slow path, the least-violation LP of a step no command makes safe. One
// implementation, called by the agent node and the reference simulator.
//
// Why compiled: per step the Python filter built its rows as some forty numpy operations on
// arrays of a handful of bodies, 220-276 us per call (docs/safety.md), more than the control
// law; here it is a few microseconds. Expressions keep the order of the numpy code they
// replaced; the module is built without contraction, so every host rounds alike.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

constexpr int kBoundSides = 16;   // the polygon inscribed in the acceleration disk
constexpr double kTol = 1e-9;     // feasibility tolerance of a row [m/s^2 or m/s]
constexpr double kFloor = 1e-6;   // least distance to a barrier's zero level under a root [m]
constexpr double kPlanShare = 0.9;  // the share of the braking b the barriers plan with

struct Bounds {
  double body_radius, margin, accel, disturbance, lag, period, gamma;
  bool first_order;
  double braking_;  // b: SafetyBounds.braking, given (one formula, in Python) [m/s^2]

  double apothem() const { return std::cos(M_PI / kBoundSides); }
  double braking() const { return braking_; }
  // D = 2 r + margin / 2: the pair barriers' zero level. Random starts are drawn 2 r + margin
  // apart, so a swarm at rest starts with room to brake in [m].
  double pair_distance() const { return 2.0 * body_radius + 0.5 * margin; }
};

// Rows G u <= k, two doubles of G per row.
struct Rows {
  std::vector<double> g, k;
  void add(double gx, double gy, double kk) {
    g.push_back(gx);
    g.push_back(gy);
    k.push_back(kk);
  }
  size_t size() const { return k.size(); }
};

struct BodyArrays {
  const double *q, *w, *age, *acc;  // (m, 2), (m, 2), (m,), (m, 2)
  size_t m;
};

// (T_u, T_v): a velocity lagging its command u with time constant lag moves a held step by
// T_u u + T_v v0 from velocity v0 (the exact first-order response) [s].
void lag_factors(const Bounds &b, double &t_u, double &t_v) {
  if (b.lag <= 0.0) {
    t_u = b.period;
    t_v = 0.0;
    return;
  }
  const double c = b.lag * (1.0 - std::exp(-b.period / b.lag));
  t_u = b.period - c;
  t_v = c;
}

// Rows G u <= k for each body heard: agent i's half of the pair barrier condition of Wang et
// al. (eq. 14 barrier, eq. 17 split), made robust to the beacons' age, the reaction time react
// [s] and the disturbance; extra_d [m] widens D per body, extra_v [m/s] is a further velocity
// error. The barrier h = sqrt(2 a_s (|dp| - D')) + n . dv - e_v - 2 A react, a_s = 2 (0.9 b).
void di_rows(double px, double py, double vx, double vy, const double *q, const double *w,
             const double *age, size_t m, const Bounds &b, double react,
             const double *extra_d, double extra_v, Rows &out) {
  const double a_peer = b.accel + b.disturbance;
  const double a_rel = 2.0 * a_peer;
  const double a_s = 2.0 * kPlanShare * std::max(b.braking(), 1e-9);
  for (size_t j = 0; j < m; ++j) {
    const double qx = q[2 * j] + w[2 * j] * age[j];
    const double qy = q[2 * j + 1] + w[2 * j + 1] * age[j];
    const double e_p = 0.5 * a_peer * age[j] * age[j] + (extra_d ? extra_d[j] : 0.0);
    const double e_v = a_peer * age[j] + extra_v;
    const double dpx = px - qx, dpy = py - qy;
    const double dvx = vx - w[2 * j], dvy = vy - w[2 * j + 1];
    const double d = std::max(std::hypot(dpx, dpy), 1e-12);
    const double nx = dpx / d, ny = dpy / d;
    const double ndv = nx * dvx + ny * dvy;
    const double closing = std::max(-ndv, 0.0) + e_v;
    const double big_d = b.pair_distance() + e_p + closing * react + 0.5 * a_rel * react * react;
    const double gap = d - big_d;
    const double root = std::sqrt(2.0 * a_s * std::max(gap, kFloor));
    const double h = root + ndv - e_v - a_rel * react;
    const double tangential = ((dvx * dvx + dvy * dvy) - ndv * ndv) / d;
    const double b_pair = b.gamma * h + a_s * ndv / root + tangential;
    const double inside = 0.5 * b.gamma * (ndv - e_v - a_rel * react) - b.disturbance;
    const double k = gap > kFloor ? 0.5 * b_pair - b.disturbance
                                  : std::max(inside, -std::max(b.braking(), 0.0));
    out.add(-nx, -ny, k);
  }
}

// Rows keeping the body inside every edge: the barrier sqrt(2 b s) - m . v of the distance s to
// the edge (the agent alone brakes), robust like the pair rows; extra_s [m] per edge.
void di_walls(double px, double py, double vx, double vy, const double *normals,
              const double *offsets, size_t e, const Bounds &b, double react,
              const double *extra_s, double extra_v, Rows &out) {
  const double a_own = b.accel + b.disturbance;
  const double bb = kPlanShare * std::max(b.braking(), 1e-9);
  for (size_t i = 0; i < e; ++i) {
    const double mx = normals[2 * i], my = normals[2 * i + 1];
    const double mv = (mx * vx + my * vy) + extra_v;
    double s = offsets[i] - (mx * px + my * py) - b.body_radius - 0.25 * b.margin -
               (extra_s ? extra_s[i] : 0.0);
    s = s - std::max(mv, 0.0) * react - 0.5 * a_own * react * react;
    const double root = std::sqrt(2.0 * bb * std::max(s, kFloor));
    const double h = root - mv - a_own * react;
    const double inside = b.gamma * (-mv - a_own * react) - b.disturbance;
    const double k = s > kFloor ? b.gamma * h - bb * mv / root - b.disturbance
                                : std::max(inside, -std::max(b.braking(), 0.0));
    out.add(mx, my, k);
  }
}

// Rows of a single integrator: agent i's half of n . (u_i - u_j) >= -gamma (|dp| - D), from the
// convexity bound |dp'| >= n . (dp + T_u du + T_v dv0) of a held (lagged) step; a peer's beacon
// age widens D by what its bounded velocity change can have moved it [m/s].
void si_rows(double px, double py, double vx, double vy, const BodyArrays &bodies,
             const Bounds &b, Rows &out) {
  double t_u, t_v;
  lag_factors(b, t_u, t_v);
  for (size_t j = 0; j < bodies.m; ++j) {
    const double *q = bodies.q, *w = bodies.w, *age = bodies.age;
    const double qx = q[2 * j] + w[2 * j] * age[j];
    const double qy = q[2 * j + 1] + w[2 * j + 1] * age[j];
    const double big_d = b.pair_distance() + 0.5 * b.accel * age[j] * age[j];
    const double dpx = px - qx, dpy = py - qy;
    const double d = std::max(std::hypot(dpx, dpy), 1e-12);
    const double nx = dpx / d, ny = dpy / d;
    const double drift = t_v * (nx * (vx - w[2 * j]) + ny * (vy - w[2 * j + 1]));
    out.add(-nx, -ny, (0.5 * b.gamma * b.period * (d - big_d) + 0.5 * drift) / t_u);
  }
}

// Rows of a single integrator: the step's end stays inside each edge, m . p' <= c - r, closing
// at most gamma T of the distance left per step [m/s].
void si_walls(double px, double py, double vx, double vy, const double *normals,
              const double *offsets, size_t e, const Bounds &b, Rows &out) {
  double t_u, t_v;
  lag_factors(b, t_u, t_v);
  for (size_t i = 0; i < e; ++i) {
    const double mx = normals[2 * i], my = normals[2 * i + 1];
    const double s = offsets[i] - (mx * px + my * py) - b.body_radius - 0.25 * b.margin;
    out.add(mx, my, (b.gamma * b.period * s - t_v * (mx * vx + my * vy)) / t_u);
  }
}

// SafetyFilter.rows: every safety row (bodies, then edges) at (p, v); applied is the lagging
// double integrator's applied acceleration (the lead state below).
Rows safety_rows(const Bounds &b, const double *normals, const double *offsets, size_t e,
                 double px, double py, double vx, double vy, const BodyArrays &bodies,
                 bool known, double ax, double ay) {
  Rows r;
  const double react = b.period + b.lag;
  if (!b.first_order && b.lag > 0.0) {
    // The lead state x = p + tau v, w = v + tau a, in which the lag is gone (w_dot = u + g
    // exactly): the ideal rows apply to it with one period of reaction. What it hides is
    // bounded: a peer's applied acceleration (tau a of lead-velocity error unless its beacon
    // carries it), the tau g drift, and the bodies' tau |v_i - v_j| offset (tau |m . v| to an edge).
    const double tau = b.lag;
    const double xx = px + tau * vx, xy = py + tau * vy;
    const double wx = vx + tau * ax, wy = vy + tau * ay;
    std::vector<double> lq(2 * bodies.m), lw(2 * bodies.m), extra_d(bodies.m);
    for (size_t j = 0; j < bodies.m; ++j) {
      for (int c = 0; c < 2; ++c) {
        const double qv = bodies.w[2 * j + c];
        lq[2 * j + c] = bodies.q[2 * j + c] + tau * qv;
        lw[2 * j + c] = qv + tau * bodies.acc[2 * j + c];  // 0 where a beacon has none
      }
      const double dvx = vx - bodies.w[2 * j], dvy = vy - bodies.w[2 * j + 1];
      extra_d[j] = tau * std::hypot(dvx, dvy) + tau * b.disturbance * bodies.age[j];
    }
    const double extra_v = tau * (2.0 * b.disturbance + (known ? 0.0 : b.accel));
    di_rows(xx, xy, wx, wy, lq.data(), lw.data(), bodies.age, bodies.m, b, b.period,
            extra_d.data(), extra_v, r);
    std::vector<double> extra_s(e);
    for (size_t i = 0; i < e; ++i) {
      extra_s[i] = tau * std::max(-(normals[2 * i] * vx + normals[2 * i + 1] * vy), 0.0);
    }
    di_walls(xx, xy, wx, wy, normals, offsets, e, b, b.period, extra_s.data(),
             tau * b.disturbance, r);
    return r;
  }
  if (b.first_order && b.accel > 0.0) {
    // A bounded velocity change makes the first-order robot brake like a double integrator:
    // the rows of its acceleration (u - v) / max(T, tau).
    di_rows(px, py, vx, vy, bodies.q, bodies.w, bodies.age, bodies.m, b, react, nullptr, 0.0, r);
    di_walls(px, py, vx, vy, normals, offsets, e, b, react, nullptr, 0.0, r);
    const double scale = std::max(b.period, b.lag);
    for (size_t i = 0; i < r.size(); ++i) {
      r.k[i] = r.k[i] * scale + (r.g[2 * i] * vx + r.g[2 * i + 1] * vy);
    }
    return r;
  }
  if (b.first_order) {
    si_rows(px, py, vx, vy, bodies, b, r);
    si_walls(px, py, vx, vy, normals, offsets, e, b, r);
  } else {
    di_rows(px, py, vx, vy, bodies.q, bodies.w, bodies.age, bodies.m, b, react, nullptr, 0.0, r);
    di_walls(px, py, vx, vy, normals, offsets, e, b, react, nullptr, 0.0, r);
  }
  return r;
}

// The command bound as rows: the 16-gon inscribed in |u| <= a (double integrator), or in
// |u - v| <= a T about the present velocity (single, its bounded change per period); none without
// a bound, or on a lagging single integrator (the bound acts on the lag's input).
Rows bound_rows(const Bounds &b, double vx, double vy) {
  Rows r;
  if (b.accel <= 0.0 || (b.first_order && b.lag > 0.0)) {
    return r;
  }
  for (int s = 0; s < kBoundSides; ++s) {
    const double ang = 2.0 * M_PI * s / kBoundSides;
    const double nx = std::cos(ang), ny = std::sin(ang);
    r.add(nx, ny, b.first_order ? (nx * vx + ny * vy) + b.accel * b.period * b.apothem()
                                : b.accel * b.apothem());
  }
  return r;
}

// argmin |u - u0|^2 s.t. G u <= k in the plane, by its active sets: u0, the projection on one
// line or the crossing of two (rows of G are unit vectors); false when infeasible.
bool nearest(double u0x, double u0y, const Rows &r, double &ux, double &uy) {
  const size_t m = r.size();
  std::vector<double> slack(m);
  bool all = true;
  for (size_t i = 0; i < m; ++i) {
    slack[i] = r.k[i] - (r.g[2 * i] * u0x + r.g[2 * i + 1] * u0y);
    all = all && slack[i] >= -kTol;
  }
  if (all) {
    ux = u0x;
    uy = u0y;
    return true;
  }
  bool found = false;
  double best = 0.0;
  auto consider = [&](double cx, double cy) {
    for (size_t i = 0; i < m; ++i) {
      if ((cx * r.g[2 * i] + cy * r.g[2 * i + 1]) > r.k[i] + kTol * (1.0 + std::fabs(r.k[i]))) {
        return;
      }
    }
    const double dx = cx - u0x, dy = cy - u0y;
    const double dist = dx * dx + dy * dy;
    if (!found || dist < best) {  // the first of equals, as argmin
      found = true;
      best = dist;
      ux = cx;
      uy = cy;
    }
  };
  for (size_t i = 0; i < m; ++i) {
    consider(u0x + slack[i] * r.g[2 * i], u0y + slack[i] * r.g[2 * i + 1]);
  }
  for (size_t i = 0; i < m; ++i) {
    for (size_t j = i + 1; j < m; ++j) {
      const double gi0 = r.g[2 * i], gi1 = r.g[2 * i + 1];
      const double gj0 = r.g[2 * j], gj1 = r.g[2 * j + 1];
      const double det = gi0 * gj1 - gi1 * gj0;
      if (!(std::fabs(det) > 1e-12)) {
        continue;
      }
      consider((r.k[i] * gj1 - r.k[j] * gi1) / det, (gi0 * r.k[j] - gj0 * r.k[i]) / det);
    }
  }
  return found;
}

Bounds bounds_of(py::tuple t) {
  if (t.size() != 9) {
    throw std::invalid_argument("bounds: expected (body_radius, margin, accel, disturbance, "
                                "lag, period, gamma, first_order, braking)");
  }
  return Bounds{t[0].cast<double>(), t[1].cast<double>(), t[2].cast<double>(),
                t[3].cast<double>(), t[4].cast<double>(), t[5].cast<double>(),
                t[6].cast<double>(), t[7].cast<bool>(), t[8].cast<double>()};
}

using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;

const double *rows_of(const Arr &a, size_t cols, const char *what, size_t &n) {
  if (a.ndim() == 1 && a.shape(0) == 0) {
    n = 0;
    return a.data();
  }
  if ((cols == 1 && a.ndim() != 1) || (cols > 1 && (a.ndim() != 2 || a.shape(1) != 2))) {
    throw std::invalid_argument(std::string(what) + ": expected shape (m" +
                                (cols > 1 ? ", 2)" : ",)"));
  }
  n = static_cast<size_t>(a.shape(0));
  return a.data();
}

struct Inputs {
  Bounds b;
  const double *normals, *offsets;
  size_t e;
  BodyArrays bodies;
};

Inputs inputs_of(py::tuple bounds, const Arr &normals, const Arr &offsets, const Arr &q,
                 const Arr &w, const Arr &age, const Arr &acc) {
  Inputs in{bounds_of(bounds), nullptr, nullptr, 0, {}};
  size_t e2, m, m2, m3, m4;
  in.normals = rows_of(normals, 2, "normals", in.e);
  in.offsets = rows_of(offsets, 1, "offsets", e2);
  if (e2 != in.e) {
    throw std::invalid_argument("offsets: one per normal");
  }
  const double *qd = rows_of(q, 2, "positions", m);
  const double *wd = rows_of(w, 2, "velocities", m2);
  const double *ad = rows_of(age, 1, "ages", m3);
  const double *cd = rows_of(acc, 2, "accelerations", m4);
  if (m2 != m || m3 != m || m4 != m) {
    throw std::invalid_argument("bodies: positions, velocities, ages and accelerations differ "
                                "in length");
  }
  in.bodies = BodyArrays{qd, wd, ad, cd, m};
  return in;
}

py::array_t<double> as_g(const Rows &r) {
  py::array_t<double> g({static_cast<py::ssize_t>(r.size()), static_cast<py::ssize_t>(2)});
  std::copy(r.g.begin(), r.g.end(), g.mutable_data());
  return g;
}

py::array_t<double> as_k(const Rows &r) {
  py::array_t<double> k(static_cast<py::ssize_t>(r.size()));
  std::copy(r.k.begin(), r.k.end(), k.mutable_data());
  return k;
}

}  // namespace

void register_safety(py::module_ &mod) {
  mod.def(
      "safety_rows",
      [](py::tuple bounds, const Arr &normals, const Arr &offsets, double px, double py,
         double vx, double vy, const Arr &q, const Arr &w, const Arr &age, const Arr &acc,
         bool known, double ax, double ay) {
        Inputs in = inputs_of(bounds, normals, offsets, q, w, age, acc);
        Rows r = safety_rows(in.b, in.normals, in.offsets, in.e, px, py, vx, vy, in.bodies,
                             known, ax, ay);
        Rows rb = bound_rows(in.b, vx, vy);
        return py::make_tuple(as_g(r), as_k(r), as_g(rb), as_k(rb));
      },
      py::arg("bounds"), py::arg("normals"), py::arg("offsets"), py::arg("px"), py::arg("py"),
      py::arg("vx"), py::arg("vy"), py::arg("q"), py::arg("w"), py::arg("age"), py::arg("acc"),
      py::arg("known"), py::arg("ax"), py::arg("ay"),
      "(G, k, G_bound, k_bound): the safety rows (bodies, then edges) and the bound's.");
  mod.def(
      "safety_filter",
      [](py::tuple bounds, const Arr &normals, const Arr &offsets, double px, double py,
         double vx, double vy, double unx, double uny, const Arr &q, const Arr &w,
         const Arr &age, const Arr &acc, bool known, double ax, double ay) -> py::tuple {
        Inputs in = inputs_of(bounds, normals, offsets, q, w, age, acc);
        Rows r = safety_rows(in.b, in.normals, in.offsets, in.e, px, py, vx, vy, in.bodies,
                             known, ax, ay);
        const int n = static_cast<int>(r.size());
        bool nominal = true;
        for (size_t i = 0; i < r.size() && nominal; ++i) {
          nominal = (r.g[2 * i] * unx + r.g[2 * i + 1] * uny) <= r.k[i] + kTol;
        }
        if (nominal) {
          return py::make_tuple(unx, uny, 0, n);
        }
        Rows all = r;
        Rows rb = bound_rows(in.b, vx, vy);
        all.g.insert(all.g.end(), rb.g.begin(), rb.g.end());
        all.k.insert(all.k.end(), rb.k.begin(), rb.k.end());
        double ux = 0.0, uy = 0.0;
        if (nearest(unx, uny, all, ux, uy)) {
          return py::make_tuple(ux, uy, 1, n);
        }
        return py::make_tuple(0.0, 0.0, 2, n);
      },
      py::arg("bounds"), py::arg("normals"), py::arg("offsets"), py::arg("px"), py::arg("py"),
      py::arg("vx"), py::arg("vy"), py::arg("unx"), py::arg("uny"), py::arg("q"), py::arg("w"),
      py::arg("age"), py::arg("acc"), py::arg("known"), py::arg("ax"), py::arg("ay"),
      "(ux, uy, status, rows): status 0 the nominal command is safe, 1 changed to the nearest "
      "safe one, 2 none within the bound (the caller solves the least-violation LP).");
  mod.def(
      "nearest_feasible",
      [](double u0x, double u0y, const Arr &g, const Arr &k) -> py::object {
        size_t m, mk;
        const double *gd = rows_of(g, 2, "g", m);
        const double *kd = rows_of(k, 1, "k", mk);
        if (mk != m) {
          throw std::invalid_argument("k: one per row of g");
        }
        Rows r;
        for (size_t i = 0; i < m; ++i) {
          r.add(gd[2 * i], gd[2 * i + 1], kd[i]);
        }
        double ux, uy;
        if (!nearest(u0x, u0y, r, ux, uy)) {
          return py::none();
        }
        return py::make_tuple(ux, uy);
      },
      py::arg("u0x"), py::arg("u0y"), py::arg("g"), py::arg("k"),
      "argmin |u - u0|^2 s.t. g u <= k (unit rows), or None when infeasible.");
}
