// A sensing agent's belief update per sensor sample, compiled: the cell-wise Kalman correction of
// the oil thickness, the Gauss-Newton step of the forecast's offset toward the sample, and the
// cells where it confirms oil. uav_agent/belief.py holds the filter (its prior, prediction and
// density) and says why each step is as it is; this is Belief.correct's arithmetic on the
// sample's cells. One implementation, called by the agent node and the reference simulator.
//
// Why compiled: a radio step fuses the agent's own sample and every peer's shared one (3.5 per
// agent-step at N = 100 in lehr1984_realistic), each some thirty numpy operations on a few
// dozen cells. Element-wise expressions keep the numpy code's order; its sums (pairwise in
// numpy) are plain loops here.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

template <typename T>
T *writable(py::array_t<T> &a, py::ssize_t h, py::ssize_t w, const char *what) {
  if (a.ndim() != 2 || a.shape(0) != h || a.shape(1) != w) {
    throw std::invalid_argument(std::string(what) + ": expected the grid's shape");
  }
  if (!(a.flags() & py::array::c_style) || !a.writeable()) {
    throw std::invalid_argument(std::string(what) + ": expected a writable C-contiguous array");
  }
  return a.mutable_data();
}

// Fuse one sample: (cells fused, offset step [m] (x, y) or None, oil newly found).
py::tuple belief_correct(py::array_t<double> mean, py::array_t<double> variance,
                         py::object found_obj, py::array_t<double, py::array::c_style> prior_mean,
                         py::array_t<int64_t, py::array::c_style | py::array::forcecast> cells,
                         py::array_t<double, py::array::c_style | py::array::forcecast> thickness,
                         int64_t shift_cols, int64_t shift_rows, double resolution,
                         double align_gain, double detection_limit, double noise) {
  if (prior_mean.ndim() != 2) {
    throw std::invalid_argument("prior_mean: expected a 2-D grid");
  }
  const py::ssize_t h = prior_mean.shape(0), w = prior_mean.shape(1);
  double *m = writable(mean, h, w, "mean");
  double *p = writable(variance, h, w, "variance");
  bool *found = nullptr;
  py::array_t<bool> found_arr;
  if (!found_obj.is_none()) {
    found_arr = found_obj.cast<py::array_t<bool>>();
    found = writable(found_arr, h, w, "found");
  }
  if (cells.ndim() != 1 || thickness.ndim() != 1 || cells.shape(0) != thickness.shape(0)) {
    throw std::invalid_argument("cells and thickness: one thickness per cell");
  }
  const double *f = prior_mean.data();
  const int64_t *c = cells.data();
  const double *t = thickness.data();
  // The sample's cells moved on with the prior since it was taken, those still on the grid.
  std::vector<int64_t> rows, cols;
  std::vector<double> z;
  for (py::ssize_t i = 0; i < cells.shape(0); ++i) {
    const int64_t r = c[i] / w + shift_rows, k = c[i] % w + shift_cols;
    if (r >= 0 && r < h && k >= 0 && k < w) {
      rows.push_back(r);
      cols.push_back(k);
      z.push_back(t[i]);
    }
  }
  const size_t n = rows.size();
  // The offset's Gauss-Newton step toward the sample, over the cells where either shows oil.
  py::object step = py::none();
  if (align_gain > 0.0 && n > 0) {
    double norm = 0.0, sx = 0.0, sy = 0.0;
    bool any = false;
    for (size_t i = 0; i < n; ++i) {
      const double fz = f[rows[i] * w + cols[i]];
      if (!(z[i] > 0.0 || fz > detection_limit)) {
        continue;
      }
      any = true;
      const int64_t c0 = std::max<int64_t>(cols[i] - 1, 0), c1 = std::min<int64_t>(cols[i] + 1, w - 1);
      const int64_t r0 = std::max<int64_t>(rows[i] - 1, 0), r1 = std::min<int64_t>(rows[i] + 1, h - 1);
      const double gx = (f[rows[i] * w + c1] - f[rows[i] * w + c0]) /
                        (static_cast<double>(c1 - c0) * resolution);
      const double gy = (f[r1 * w + cols[i]] - f[r0 * w + cols[i]]) /
                        (static_cast<double>(r1 - r0) * resolution);
      norm += gx * gx + gy * gy;
      const double r = z[i] - fz;
      sx += r * gx;
      sy += r * gy;
    }
    if (any && norm > 0.0) {
      double dx = -sx / norm, dy = -sy / norm;
      const double size = std::hypot(dx, dy);
      if (size > resolution) {
        dx *= resolution / size;
        dy *= resolution / size;
      }
      step = py::make_tuple(dx, dy);
    }
  }
  // Oil confirmed (thicker than twice the detection limit: a look-alike reads at the limit).
  bool found_new = false;
  if (found != nullptr) {
    for (size_t i = 0; i < n; ++i) {
      if (z[i] > 2.0 * detection_limit) {
        bool &cell = found[rows[i] * w + cols[i]];
        found_new = found_new || !cell;
        cell = true;
      }
    }
  }
  // The cell-wise Kalman correction (R: belief.observation_variance).
  for (size_t i = 0; i < n; ++i) {
    const size_t at = static_cast<size_t>(rows[i] * w + cols[i]);
    const double pv = p[at];
    const double r = (noise * z[i]) * (noise * z[i]) + detection_limit * detection_limit;
    const double total = pv + r;
    const double gain = total > 0.0 ? pv / total : 1.0;
    const double mv = m[at];
    m[at] = mv + gain * (z[i] - mv);
    p[at] = (1.0 - gain) * pv;
  }
  return py::make_tuple(static_cast<int64_t>(n), step, found_new);
}

}  // namespace

void register_belief(py::module_ &mod) {
  mod.def("belief_correct", &belief_correct, py::arg("mean"), py::arg("variance"),
          py::arg("found"), py::arg("prior_mean"), py::arg("cells"), py::arg("thickness"),
          py::arg("shift_cols"), py::arg("shift_rows"), py::arg("resolution"),
          py::arg("align_gain"), py::arg("detection_limit"), py::arg("noise"),
          "Fuse one sensor sample into mean and variance in place (found too, unless None): "
          "(cells fused, the offset's step (x, y) [m] or None, oil newly found).");
}
