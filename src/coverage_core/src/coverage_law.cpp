// The agent's control law per step, compiled: the eq. 17 centroid filter and the controllers of
// "Coverage Control of Multi-Robot System for Dynamic Cleaning of Oil Spills" (the sliding-mode
// law of eqs. 10-11 with the saturation of eq. 18), its super-twisting variant smc_smooth and the
// Lloyd baseline. One implementation, called by the agent node and the reference simulator
// through uav_agent.law (whose docstrings, and those of sliding_mode.py and super_twisting.py,
// give the derivations); TVD-D1 takes the filter from here and its law from uav_agent.tvd.
//
// Why compiled: per step the law is a few dozen operations on 2-vectors, which numpy did as a
// few dozen array temporaries (the floor table's 'control' line). Every expression keeps the
// operation order of the numpy code it replaced, and the module is built without contraction
// (-ffp-contract=off), so the agents and the reference round alike on every host.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace py = pybind11;

namespace {

enum Kind { kSmc = 0, kSmcSmooth = 1, kLloyd = 2, kTvd = 3 };

// np.sign on a finite double: -1, 0 or 1.
inline double sign(double a) { return a > 0.0 ? 1.0 : (a < 0.0 ? -1.0 : 0.0); }

// np.clip on a finite double.
inline double clip(double a, double lo, double hi) { return std::min(std::max(a, lo), hi); }

// u scaled down to |u| <= bound (no bound when bound <= 0) [m/s^2].
inline void bound_norm(double& ux, double& uy, double bound) {
  const double norm = std::hypot(ux, uy);
  if (bound > 0.0 && norm > bound) {
    const double s = bound / norm;
    ux = ux * s;
    uy = uy * s;
  }
}

// -k1 |s|^(1/2) sign(s): the continuous part of the super-twisting law.
inline double twisting(double s, double k1) { return -k1 * std::sqrt(std::abs(s)) * sign(s); }

class CoverageLaw {
 public:
  // kind: 0 smc, 1 smc_smooth, 2 lloyd, 3 tvd. gains, by kind:
  //   smc (beta, m_gain, eps, delta, lambda_margin, accel_max)
  //   smc_smooth (beta, k1, k2, layer, accel_max)
  //   lloyd (kp, kd, kappa, accel_max)
  //   tvd (kv, accel_max)
  // phi (2, 2), gamma (2,): the exact discretisation of eq. 17 (centroid_filter.filter_matrices).
  CoverageLaw(int kind, bool first_order, double xi, double theta, double period,
              py::array_t<double, py::array::c_style | py::array::forcecast> phi,
              py::array_t<double, py::array::c_style | py::array::forcecast> gamma,
              py::array_t<double, py::array::c_style | py::array::forcecast> gains)
      : kind_(kind), first_order_(first_order), xi_(xi), theta_(theta), period_(period) {
    if (kind < kSmc || kind > kTvd) throw std::invalid_argument("unknown law kind");
    if (phi.size() != 4 || gamma.size() != 2)
      throw std::invalid_argument("phi must be (2, 2) and gamma (2,)");
    static const int kGains[] = {6, 5, 4, 2};
    if (gains.size() != kGains[kind])
      throw std::invalid_argument("law kind " + std::to_string(kind) + " takes " +
                                  std::to_string(kGains[kind]) + " gains, got " +
                                  std::to_string(gains.size()));
    const double* p = phi.data();
    std::copy(p, p + 4, phi_);
    gamma_[0] = gamma.data()[0];
    gamma_[1] = gamma.data()[1];
    std::fill(gain_, gain_ + 6, 0.0);
    std::copy(gains.data(), gains.data() + gains.size(), gain_);
  }

  // One control step at position p [m], velocity v [m/s] toward the goal g [m] (the raw
  // centroid, or its safe stand-in): rows C^a, dC^a, ddC^a of eq. 17 at this step, the error
  // e = p - g of eq. 8, sigma of eq. 10 (zeros for controllers without one) and the command u
  // [m/s^2] or [m/s]. The filter then advances one period with g held. (dx, dy): TVD's
  // desired velocity p_dot [m/s] (tvd.py), ignored by the other kinds.
  py::array_t<double> step(double px, double py_, double vx, double vy, double gx, double gy,
                           double dx, double dy) {
    if (!started_) {  // at rest on the first raw centroid seen
      pos_[0] = gx;
      pos_[1] = gy;
      vel_[0] = vel_[1] = 0.0;
      started_ = true;
    }
    py::array_t<double> out({6, 2});
    double* o = out.mutable_data();
    const double g[2] = {gx, gy}, p[2] = {px, py_}, v[2] = {vx, vy};
    for (int a = 0; a < 2; ++a) {
      o[a] = pos_[a];
      o[2 + a] = vel_[a];
      // ddC^a = -2 xi theta dC^a - theta^2 (C^a - C), eq. 17.
      o[4 + a] = -2.0 * xi_ * theta_ * vel_[a] - theta_ * theta_ * (pos_[a] - g[a]);
      o[6 + a] = p[a] - g[a];
    }
    double* sigma = o + 8;
    double* u = o + 10;
    const double* cf_vel = o + 2;
    const double* cf_acc = o + 4;
    const double* z1 = o + 6;
    sigma[0] = sigma[1] = u[0] = u[1] = 0.0;
    switch (kind_) {
      case kSmc: smc(z1, v, cf_vel, cf_acc, sigma, u); break;
      case kSmcSmooth: super_twisting(z1, v, cf_vel, cf_acc, sigma, u); break;
      case kLloyd: lloyd(z1, v, cf_vel, u); break;
      default: tvd(dx, dy, v, u); break;
    }
    // x+ = Phi x + Gamma C per axis (the held-input update of eq. 17).
    for (int a = 0; a < 2; ++a) {
      const double x0 = pos_[a], x1 = vel_[a];
      pos_[a] = phi_[0] * x0 + phi_[1] * x1 + gamma_[0] * g[a];
      vel_[a] = phi_[2] * x0 + phi_[3] * x1 + gamma_[1] * g[a];
    }
    return out;
  }

  // Back to take-off: the filter restarts on the next goal, the super-twisting state at zero.
  void reset() {
    started_ = false;
    w_[0] = w_[1] = 0.0;
  }

  // The filter state (C^a [m], dC^a [m/s]) and the super-twisting w, for tests and the log.
  py::tuple state() const {
    return py::make_tuple(started_, py::make_tuple(pos_[0], pos_[1]),
                          py::make_tuple(vel_[0], vel_[1]), py::make_tuple(w_[0], w_[1]));
  }

  int kind() const { return kind_; }
  bool first_order() const { return first_order_; }

 private:
  // Eqs. 10, 11 and 18 (sliding_mode.py): z1 = e, z2 = v - dC^a.
  void smc(const double* z1, const double* v, const double* dc, const double* ddc, double* sigma,
           double* u) const {
    const double beta = gain_[0], m = gain_[1], eps = gain_[2], delta = gain_[3];
    const double lam = beta + gain_[4];
    for (int a = 0; a < 2; ++a) {
      const double z2 = v[a] - dc[a];
      const double root = beta * sign(z1[a]) * std::sqrt(std::abs(z1[a]));
      sigma[a] = z2 + root;
      if (first_order_) {  // the velocity is the input: sigma = 0 imposed directly
        u[a] = dc[a] - root;
      } else {
        const double rate = clip(z2 / std::sqrt(std::abs(z1[a]) + delta), -lam, lam);
        u[a] = ddc[a] - 0.5 * beta * rate - m * clip(sigma[a] / eps, -1.0, 1.0);
      }
    }
    if (!first_order_) bound_norm(u[0], u[1], gain_[5]);
  }

  // smc_smooth (super_twisting.py): the layered surface and Levant's reaching law.
  void super_twisting(const double* z1, const double* v, const double* dc, const double* ddc,
                      double* sigma, double* u) {
    const double beta = gain_[0], k1 = gain_[1], k2 = gain_[2], layer = gain_[3];
    const double accel_max = gain_[4];
    const double root_l = std::sqrt(layer);
    for (int a = 0; a < 2; ++a) {
      if (first_order_) {  // sigma = z1, relative degree one
        sigma[a] = z1[a];
        u[a] = dc[a] + twisting(z1[a], k1) + w_[a];
        w_[a] = w_[a] - period_ * k2 * sign(z1[a]);
        continue;
      }
      const double mag = std::abs(z1[a]);
      const bool inside = mag < layer;
      const double phi = inside ? z1[a] / root_l : sign(z1[a]) * std::sqrt(mag);
      const double dphi = inside ? 1.0 / root_l : 0.5 / std::sqrt(mag);
      const double z2 = v[a] - dc[a];
      sigma[a] = z2 + beta * phi;
      u[a] = ddc[a] - beta * dphi * z2 + twisting(sigma[a], k1) + w_[a];
      w_[a] = w_[a] - period_ * k2 * sign(sigma[a]);
    }
    if (first_order_) return;
    if (accel_max > 0.0) {  // anti-windup: w alone never asks for more than the bound
      w_[0] = clip(w_[0], -accel_max, accel_max);
      w_[1] = clip(w_[1], -accel_max, accel_max);
    }
    bound_norm(u[0], u[1], accel_max);
  }

  // Cortes et al.'s Lloyd law (controllers.py): kappa (C - p), or a PD toward C.
  void lloyd(const double* e, const double* v, const double* dc, double* u) const {
    const double kp = gain_[0], kd = gain_[1], kappa = gain_[2];
    for (int a = 0; a < 2; ++a)
      u[a] = first_order_ ? -kappa * e[a] : -kp * e[a] - kd * (v[a] - dc[a]);
    if (!first_order_) bound_norm(u[0], u[1], gain_[3]);
  }

  // TVD-D1's p_dot as the command of a single integrator, or tracked by u = kv (p_dot - v).
  void tvd(double dx, double dy, const double* v, double* u) const {
    if (first_order_) {
      u[0] = dx;
      u[1] = dy;
      return;
    }
    u[0] = gain_[0] * (dx - v[0]);
    u[1] = gain_[0] * (dy - v[1]);
    bound_norm(u[0], u[1], gain_[1]);
  }

  int kind_;
  bool first_order_;
  double xi_, theta_, period_;
  double phi_[4], gamma_[2];
  double gain_[6];
  bool started_ = false;
  double pos_[2] = {0.0, 0.0}, vel_[2] = {0.0, 0.0};  // C^a [m], dC^a [m/s]
  double w_[2] = {0.0, 0.0};                          // super-twisting state
};

}  // namespace

void register_law(py::module_& mod) {
  py::class_<CoverageLaw>(mod, "CoverageLaw",
                          "The eq. 17 filter and one controller of an agent, per step.")
      .def(py::init<int, bool, double, double, double, py::array_t<double>,
                    py::array_t<double>, py::array_t<double>>(),
           py::arg("kind"), py::arg("first_order"), py::arg("xi"), py::arg("theta"),
           py::arg("period"), py::arg("phi"), py::arg("gamma"), py::arg("gains"))
      .def("step", &CoverageLaw::step, py::arg("px"), py::arg("py"), py::arg("vx"),
           py::arg("vy"), py::arg("gx"), py::arg("gy"), py::arg("dx") = 0.0, py::arg("dy") = 0.0,
           "Rows C^a, dC^a, ddC^a, e, sigma, u (6, 2) of this step; advances the filter.")
      .def("reset", &CoverageLaw::reset, "Back to take-off (filter and integral state).")
      .def("state", &CoverageLaw::state, "(started, C^a, dC^a, w).")
      .def_property_readonly("kind", &CoverageLaw::kind)
      .def_property_readonly("first_order", &CoverageLaw::first_order);
}
