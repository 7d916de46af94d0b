// The compiled message path: a subscription's serialized messages taken in one call, and the
// run's message code (keyed BLAKE2b, RFC 7693) made and checked without Python's hashlib.
//
// rclpy's take_message(raw=True) allocates a serialized message and builds a message-info
// dict of four timestamps and counters for every message, and a drain ends in one more take
// that finds nothing: about 13 us per message delivered to an agent (the floor table's
// 'take'). Here one call takes up to `bound` messages into one reused buffer and hands back
// their bytes. The code was a hashlib copy, update, digest and compare_digest per message
// (four Python calls); here it is one. Both run with the GIL held: the executors that call
// them are single-threaded, and releasing the GIL costs more than a take.
#include <pybind11/pybind11.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include "rcl/error_handling.h"
#include "rcl/publisher.h"
#include "rcl/subscription.h"
#include "rmw/serialized_message.h"

namespace py = pybind11;

namespace {

// --- BLAKE2b, RFC 7693 -------------------------------------------------------------------------
constexpr std::array<uint64_t, 8> kIv = {
    0x6a09e667f3bcc908ULL, 0xbb67ae8584caa73bULL, 0x3c6ef372fe94f82bULL, 0xa54ff53a5f1d36f1ULL,
    0x510e527fade682d1ULL, 0x9b05688c2b3e6c1fULL, 0x1f83d9abfb41bd6bULL, 0x5be0cd19137e2179ULL};

constexpr uint8_t kSigma[12][16] = {
    {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15},
    {14, 10, 4, 8, 9, 15, 13, 6, 1, 12, 0, 2, 11, 7, 5, 3},
    {11, 8, 12, 0, 5, 2, 15, 13, 10, 14, 3, 6, 7, 1, 9, 4},
    {7, 9, 3, 1, 13, 12, 11, 14, 2, 6, 5, 10, 4, 0, 15, 8},
    {9, 0, 5, 7, 2, 4, 10, 15, 14, 1, 11, 12, 6, 8, 3, 13},
    {2, 12, 6, 10, 0, 11, 8, 3, 4, 13, 7, 5, 15, 14, 1, 9},
    {12, 5, 1, 15, 14, 13, 4, 10, 0, 7, 6, 3, 9, 2, 8, 11},
    {13, 11, 7, 14, 12, 1, 3, 9, 5, 0, 15, 4, 8, 6, 2, 10},
    {6, 15, 14, 9, 11, 3, 0, 8, 12, 2, 13, 7, 1, 4, 10, 5},
    {10, 2, 8, 4, 7, 6, 1, 5, 15, 11, 9, 14, 3, 12, 13, 0},
    {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15},
    {14, 10, 4, 8, 9, 15, 13, 6, 1, 12, 0, 2, 11, 7, 5, 3}};

constexpr size_t kBlock = 128;

inline uint64_t rotr(uint64_t x, int n) { return (x >> n) | (x << (64 - n)); }

inline uint64_t load64(const uint8_t *p) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) {
    v = (v << 8) | p[i];  // little-endian on every host
  }
  return v;
}

struct Blake2b {
  uint64_t h[8];
  uint64_t t[2] = {0, 0};  // bytes compressed so far
  uint8_t buf[kBlock] = {};
  size_t n = 0;  // bytes in buf
  size_t out_len;

  Blake2b(size_t out, const uint8_t *key, size_t key_len) : out_len(out) {
    for (int i = 0; i < 8; ++i) {
      h[i] = kIv[i];
    }
    h[0] ^= 0x01010000ULL ^ (static_cast<uint64_t>(key_len) << 8) ^ out;  // fanout 1, depth 1
    if (key_len > 0) {
      std::memcpy(buf, key, key_len);  // the key is the first block, zero padded
      n = kBlock;
    }
  }

  void compress(bool last) {
    uint64_t m[16], v[16];
    for (int i = 0; i < 16; ++i) {
      m[i] = load64(buf + 8 * i);
    }
    for (int i = 0; i < 8; ++i) {
      v[i] = h[i];
      v[i + 8] = kIv[i];
    }
    v[12] ^= t[0];
    v[13] ^= t[1];
    if (last) {
      v[14] = ~v[14];
    }
    auto g = [&v](int a, int b, int c, int d, uint64_t x, uint64_t y) {
      v[a] = v[a] + v[b] + x;
      v[d] = rotr(v[d] ^ v[a], 32);
      v[c] = v[c] + v[d];
      v[b] = rotr(v[b] ^ v[c], 24);
      v[a] = v[a] + v[b] + y;
      v[d] = rotr(v[d] ^ v[a], 16);
      v[c] = v[c] + v[d];
      v[b] = rotr(v[b] ^ v[c], 63);
    };
    for (const auto &s : kSigma) {
      g(0, 4, 8, 12, m[s[0]], m[s[1]]);
      g(1, 5, 9, 13, m[s[2]], m[s[3]]);
      g(2, 6, 10, 14, m[s[4]], m[s[5]]);
      g(3, 7, 11, 15, m[s[6]], m[s[7]]);
      g(0, 5, 10, 15, m[s[8]], m[s[9]]);
      g(1, 6, 11, 12, m[s[10]], m[s[11]]);
      g(2, 7, 8, 13, m[s[12]], m[s[13]]);
      g(3, 4, 9, 14, m[s[14]], m[s[15]]);
    }
    for (int i = 0; i < 8; ++i) {
      h[i] ^= v[i] ^ v[i + 8];
    }
  }

  void count(size_t bytes) {
    t[0] += bytes;
    if (t[0] < bytes) {
      ++t[1];
    }
  }

  // A full buffer is compressed only when more data follows: the last block, full or not,
  // is compressed by final() with the last-block flag.
  void update(const uint8_t *in, size_t len) {
    while (len > 0) {
      if (n == kBlock) {
        count(kBlock);
        compress(false);
        n = 0;
      }
      size_t take = std::min(kBlock - n, len);
      std::memcpy(buf + n, in, take);
      n += take;
      in += take;
      len -= take;
    }
  }

  void final(uint8_t *out) {
    count(n);
    std::memset(buf + n, 0, kBlock - n);
    compress(true);
    for (size_t i = 0; i < out_len; ++i) {
      out[i] = static_cast<uint8_t>(h[i / 8] >> (8 * (i % 8)));
    }
  }
};

// The code of one topic: BLAKE2b keyed with the run key over the topic's name, a NUL, and the
// message without its last digest-size bytes (the mac field, last in every sealed message).
class Mac {
 public:
  Mac(py::bytes key, py::bytes prefix, size_t digest_size) : base_(1, nullptr, 0) {
    std::string k = key, p = prefix;
    if (digest_size < 1 || digest_size > 64) {
      throw std::invalid_argument("digest_size " + std::to_string(digest_size) +
                                  ": BLAKE2b gives 1 to 64 bytes");
    }
    if (k.size() > 64) {
      throw std::invalid_argument("key of " + std::to_string(k.size()) +
                                  " bytes: BLAKE2b takes at most 64");
    }
    base_ = Blake2b(digest_size, reinterpret_cast<const uint8_t *>(k.data()), k.size());
    base_.update(reinterpret_cast<const uint8_t *>(p.data()), p.size());
  }

  size_t digest_size() const { return base_.out_len; }

  // The code of data (its mac field, the last digest_size bytes, not covered).
  py::bytes code(py::buffer data) const {
    py::buffer_info b = data.request();
    uint8_t out[64];
    code_of(span(b), out);
    return py::bytes(reinterpret_cast<const char *>(out), base_.out_len);
  }

  // Whether data's last digest_size bytes are its code (constant time in their content);
  // False for data too short to hold a message and a code.
  bool check(py::buffer data) const {
    py::buffer_info b = data.request();
    auto [p, len] = span(b);
    return check_bytes(p, len);
  }

  bool check_bytes(const uint8_t *p, size_t len) const {
    if (len < 4 + base_.out_len) {
      return false;
    }
    uint8_t out[64];
    code_of({p, len}, out);
    uint8_t diff = 0;
    for (size_t i = 0; i < base_.out_len; ++i) {
      diff |= out[i] ^ p[len - base_.out_len + i];
    }
    return diff == 0;
  }

  // Write data's code into its last digest_size bytes (a writable buffer: a bytearray).
  void seal(py::buffer data) const {
    py::buffer_info b = data.request(true);
    auto [p, len] = span(b);
    seal_bytes(const_cast<uint8_t *>(p), len);
  }

  void seal_bytes(uint8_t *p, size_t len) const {
    if (len < 4 + base_.out_len) {
      throw std::invalid_argument(std::to_string(len) + " bytes cannot hold a message and its " +
                                  std::to_string(base_.out_len) + "-byte mac");
    }
    code_of({p, len}, p + len - base_.out_len);
  }

 private:
  struct Span {
    const uint8_t *p;
    size_t len;
  };

  static Span span(const py::buffer_info &b) {
    if (b.ndim != 1 || b.itemsize != 1) {
      throw std::invalid_argument("expected a flat buffer of bytes");
    }
    return {static_cast<const uint8_t *>(b.ptr), static_cast<size_t>(b.size)};
  }

  void code_of(Span s, uint8_t *out) const {
    if (s.len < base_.out_len) {
      throw std::invalid_argument(std::to_string(s.len) + " bytes cannot hold a " +
                                  std::to_string(base_.out_len) + "-byte mac");
    }
    Blake2b h = base_;
    h.update(s.p, s.len - base_.out_len);
    h.final(out);
  }

  Blake2b base_;
};

// --- serialized takes --------------------------------------------------------------------------
std::string rcl_failure(const char *what) {
  std::string msg = std::string(what) + ": " + rcl_get_error_string().str;
  rcl_reset_error();
  return msg;
}

// One buffer for every take of the process (taken with the GIL held, copied out at once); rmw
// grows it to the largest message seen. Never freed: it lives as long as the module.
rcl_serialized_message_t &take_buffer() {
  static rcl_serialized_message_t msg = [] {
    rcl_serialized_message_t m = rmw_get_zero_initialized_serialized_message();
    rcutils_allocator_t alloc = rcutils_get_default_allocator();
    if (rmw_serialized_message_init(&m, 4096, &alloc) != RMW_RET_OK) {
      throw std::runtime_error("rmw_serialized_message_init failed");
    }
    return m;
  }();
  return msg;
}

// Up to bound serialized messages of a subscription (its rcl_subscription_t *, rclpy's
// handle.pointer; 0, a destroyed one, has none), each offered to consume(bytes, length) until
// it declines one: that one and every one after it come back, in order, with whether the take
// stopped at the bound.
template <typename Consume>
py::tuple take_offering(uintptr_t pointer, size_t bound, Consume consume) {
  py::list out;
  if (pointer == 0) {
    return py::make_tuple(out, false);
  }
  auto *sub = reinterpret_cast<const rcl_subscription_t *>(pointer);
  rcl_serialized_message_t &msg = take_buffer();
  bool declined = false;
  for (size_t i = 0; i < bound; ++i) {
    rmw_message_info_t info = rmw_get_zero_initialized_message_info();
    rcl_ret_t ret = rcl_take_serialized_message(sub, &msg, &info, nullptr);
    if (ret == RCL_RET_SUBSCRIPTION_TAKE_FAILED) {
      return py::make_tuple(out, false);
    }
    if (ret != RCL_RET_OK) {
      throw std::runtime_error(rcl_failure("rcl_take_serialized_message"));
    }
    if (!declined && consume(msg.buffer, msg.buffer_length)) {
      continue;
    }
    declined = true;
    out.append(py::bytes(reinterpret_cast<const char *>(msg.buffer), msg.buffer_length));
  }
  return py::make_tuple(out, true);
}

// Up to bound serialized messages of a subscription, and whether it stopped at the bound.
py::tuple take_serialized(uintptr_t pointer, size_t bound) {
  return take_offering(pointer, bound, [](const uint8_t *, size_t) { return false; });
}

// --- an agent's control steps between radio steps ------------------------------------------
// The agent node (uav_agent/agent_node.py, make_agent_path) arms this after a step it ran in
// Python when the next ones need nothing but their odometry: not a radio step, the same
// field, a cell, no beacon or sensor input. Each odometry message of the armed step is then
// taken, checked (code, CDR, finite, stamp), stepped (`step`, the node's compiled_step: the
// core's plain_step or step, the functions the reference simulator runs; at a status step
// `status` sends the status after the command), patched into the node's command template, sealed, published and recorded here, never
// seen by the executor's Python. The first message it does not take as the armed step (a
// copy, a replay, a forgery, another encoding, a field boundary) disarms it and goes to the
// node's Python callback with everything after it, in order; `sync` is called before that,
// once per take, with what ran here, so the protocol's state is the one Python would hold.
constexpr size_t kPoseSkip = 7 * 8 + 36 * 8;  // position, orientation, pose covariance [bytes]

inline uint32_t load_u32(const uint8_t *p) {
  uint32_t v;
  std::memcpy(&v, p, 4);  // little-endian hosts (the wheels' x86_64 and aarch64)
  return v;
}

inline double load_f64(const uint8_t *p) {
  double v;
  std::memcpy(&v, p, 8);
  return v;
}

inline size_t align_to(size_t off, size_t n) { return (off + n - 1) / n * n; }

// A message of little-endian CDR that starts with a std_msgs/Header: its stamp [ns], its body
// (past the 4-byte encapsulation) and the body offset just past header.frame_id.
struct Stamped {
  int64_t t_ns;
  const uint8_t *body;
  size_t size;  // [bytes] of the body
  size_t off;
};

// false for another encoding, a code that is not the topic's (mac given) or a cut header:
// the message is then the Python callback's (which deserialises, counts or logs it).
bool read_stamped(const uint8_t *p, size_t len, const Mac *mac, Stamped &out) {
  if (len < 4 + 12 || p[0] != 0 || p[1] != 1) {
    return false;
  }
  if (mac != nullptr && !mac->check_bytes(p, len)) {
    return false;
  }
  out.body = p + 4;
  out.size = len - 4;
  int32_t sec;
  std::memcpy(&sec, out.body, 4);
  out.t_ns = static_cast<int64_t>(sec) * 1000000000LL + load_u32(out.body + 4);
  out.off = 12 + static_cast<size_t>(load_u32(out.body + 8));
  return out.off <= out.size;
}

// Serialized bytes (a patched, sealed template) to rcl, then to the bag part (record, unless
// None), as SealedPublisher.publish_buffer sends and records them.
void send_bytes(const rcl_publisher_t *publisher, uint8_t *buf, size_t size,
                const py::object &record) {
  rcl_serialized_message_t out = rmw_get_zero_initialized_serialized_message();
  out.buffer = buf;
  out.buffer_length = size;
  out.buffer_capacity = size;
  out.allocator = rcutils_get_default_allocator();
  if (rcl_publish_serialized_message(publisher, &out, nullptr) != RCL_RET_OK) {
    throw std::runtime_error(rcl_failure("rcl_publish_serialized_message"));
  }
  if (!record.is_none()) {
    record(py::bytes(reinterpret_cast<const char *>(buf), size));
  }
}

class AgentPath {
 public:
  AgentPath(py::object odom_mac, py::object cmd_mac, py::bytearray cmd_buf, size_t linear_offset,
            int64_t dt_ns, int64_t divider, int64_t status_every, int64_t belief_every,
            uintptr_t publisher, py::object step, py::object record, py::object sync,
            py::object status)
      : cmd_buf_(cmd_buf), linear_offset_(linear_offset), dt_ns_(dt_ns), divider_(divider),
        status_every_(status_every), belief_every_(belief_every), publisher_(reinterpret_cast<const rcl_publisher_t *>(publisher)),
        step_(step), record_(record), sync_(sync), status_(status) {
    if (!odom_mac.is_none()) {
      odom_mac_ = odom_mac.cast<const Mac *>();
      odom_ref_ = odom_mac;
    }
    if (!cmd_mac.is_none()) {
      cmd_mac_ = cmd_mac.cast<const Mac *>();
      cmd_ref_ = cmd_mac;
    }
    if (dt_ns <= 0 || divider <= 0 || status_every <= 0 || belief_every < 0) {
      throw std::invalid_argument("dt_ns, divider and status_every must be positive, "
                                  "belief_every at least 0");
    }
    if (publisher == 0) {
      throw std::invalid_argument("publisher: a null rcl_publisher_t pointer");
    }
    if (linear_offset + 16 + (cmd_mac_ ? cmd_mac_->digest_size() : 0) >
        static_cast<size_t>(PyByteArray_GET_SIZE(cmd_buf_.ptr()))) {
      throw std::invalid_argument("linear_offset: the command template is too short for it");
    }
  }

  // Take the armed step k (and those after it, while they stay plain) from odometry stamped
  // before until_ns [ns].
  void arm(int64_t k, int64_t until_ns) {
    next_k_ = k;
    until_ns_ = until_ns;
    tiled_ = false;
    armed_ = true;
  }

  // The same, on the tiled radio: only while the tiles within half[0] and half[1] [m] of the
  // position are those of the step armed at (each box (x0, y0, x1, y1) as tiles.tiles_near
  // computes its corners), so that the node's listen_near would change no reader.
  void arm_tiled(int64_t k, int64_t until_ns, double side, double half_want, double half_keep,
                 std::array<int64_t, 8> boxes) {
    arm(k, until_ns);
    side_ = side;
    half_[0] = half_want;
    half_[1] = half_keep;
    boxes_ = boxes;
    tiled_ = true;
  }

  void disarm() { armed_ = false; }

  uint64_t stepped() const { return stepped_; }

  // Up to bound serialized messages of the odometry subscription (rcl_subscription_t *): the
  // armed steps run here; the rest is handed back, in order, with whether more may wait.
  py::tuple take(uintptr_t pointer, size_t bound) {
    py::tuple got = take_offering(pointer, bound, [this](const uint8_t *p, size_t len) {
      if (armed_ && run(p, len)) {
        return true;
      }
      armed_ = false;  // Python holds the state from here until it arms again
      return false;
    });
    if (run_since_sync_ > 0) {
      uint64_t n = run_since_sync_;
      run_since_sync_ = 0;
      sync_(n, last_k_, last_t_);
    }
    return got;
  }

 private:
  // One odometry message as the armed step: false, with nothing changed, when it is not.
  bool run(const uint8_t *p, size_t len) {
    Stamped m;
    if (!read_stamped(p, len, odom_mac_, m)) {
      return false;
    }
    const uint8_t *body = m.body;
    size_t n = m.size;
    size_t off = align_to(m.off, 4);
    if (off + 4 > n) {
      return false;
    }
    off = align_to(off + 4 + static_cast<size_t>(load_u32(body + off)), 8);  // child_frame_id
    if (off + kPoseSkip + 24 > n || off > n) {
      return false;
    }
    double px = load_f64(body + off), py = load_f64(body + off + 8);
    double vx = load_f64(body + off + kPoseSkip), vy = load_f64(body + off + kPoseSkip + 8);
    if (!std::isfinite(px * 0.0 + py * 0.0 + vx * 0.0 + vy * 0.0)) {
      return false;
    }
    int64_t t = m.t_ns;
    if (t < 0 || t % dt_ns_ != 0) {
      return false;
    }
    int64_t k = t / dt_ns_;
    if (k != next_k_ || t >= until_ns_ || k % divider_ == 0) {
      return false;
    }
    // A status step: step(..., True) keeps what the status reports; status(t) sends it, and
    // at a belief step the belief, once the command is out (the order of the node's run_step).
    bool status = k % status_every_ == 0 && !status_.is_none();
    bool report = status || (belief_every_ > 0 && k % belief_every_ == 0 && !status_.is_none());
    if (tiled_ && !same_tiles(px, py)) {
      return false;  // the node's Python moves its tile readers
    }
    double u[2] = {0.0, 0.0};
    if (!step_.is_none()) {
      try {
        auto pair = step_(t, px, py, vx, vy, status).cast<std::pair<double, double>>();
        u[0] = pair.first;
        u[1] = pair.second;
      } catch (py::error_already_set &) {
        return false;  // the node's Python runs this step and logs what it raises
      }
    }
    auto *buf = reinterpret_cast<uint8_t *>(PyByteArray_AS_STRING(cmd_buf_.ptr()));
    size_t size = static_cast<size_t>(PyByteArray_GET_SIZE(cmd_buf_.ptr()));
    int32_t out_sec = static_cast<int32_t>(t / 1000000000LL);
    uint32_t out_nanosec = static_cast<uint32_t>(t % 1000000000LL);
    std::memcpy(buf + 4, &out_sec, 4);
    std::memcpy(buf + 8, &out_nanosec, 4);
    std::memcpy(buf + linear_offset_, u, 16);
    if (cmd_mac_ != nullptr) {
      cmd_mac_->seal_bytes(buf, size);
    }
    send_bytes(publisher_, buf, size, record_);
    if (report) {
      status_(t);
    }
    next_k_ = k + 1;
    last_k_ = k;
    last_t_ = t;
    ++run_since_sync_;
    ++stepped_;
    return true;
  }

  // tiles.tile_of of the corners of the squares of half-width half_ about (x, y), as
  // tiles_near computes them (the same double operations, so the same floors).
  bool same_tiles(double x, double y) const {
    for (int i = 0; i < 2; ++i) {
      double h = half_[i];
      int64_t got[4] = {static_cast<int64_t>(std::floor((x - h) / side_)),
                        static_cast<int64_t>(std::floor((y - h) / side_)),
                        static_cast<int64_t>(std::floor((x + h) / side_)),
                        static_cast<int64_t>(std::floor((y + h) / side_))};
      for (int j = 0; j < 4; ++j) {
        if (got[j] != boxes_[4 * i + j]) {
          return false;
        }
      }
    }
    return true;
  }

  const Mac *odom_mac_ = nullptr;
  const Mac *cmd_mac_ = nullptr;
  py::object odom_ref_, cmd_ref_;  // keep the Macs alive
  py::bytearray cmd_buf_;  // the node's command template (StampedLinearWriter.buf)
  size_t linear_offset_;
  int64_t dt_ns_, divider_, status_every_, belief_every_;
  const rcl_publisher_t *publisher_;
  py::object step_, record_, sync_, status_;
  bool armed_ = false;
  bool tiled_ = false;
  double side_ = 0.0, half_[2] = {0.0, 0.0};
  std::array<int64_t, 8> boxes_{};
  int64_t next_k_ = -1, until_ns_ = 0, last_k_ = -1, last_t_ = 0;
  uint64_t run_since_sync_ = 0, stepped_ = 0;
};

// --- the world's odometry of a step ----------------------------------------------------------
// The world sends every agent its odometry of t_k (world_node.publish_state): per agent, its
// template (cdr.OdometryWriter's bytes) patched with the stamp, position and velocity, sealed
// for its topic, published through rcl and appended to the bag part. In Python each was a
// patch, a seal, a copy, a publish and an append: five calls around one send.
class OdometryFanout {
 public:
  OdometryFanout(py::list buffers, std::vector<size_t> pos_offsets,
                 std::vector<size_t> vel_offsets, py::list macs,
                 std::vector<uintptr_t> publishers, py::list records)
      : pos_(std::move(pos_offsets)), vel_(std::move(vel_offsets)),
        publishers_(std::move(publishers)) {
    size_t n = py::len(buffers);
    if (pos_.size() != n || vel_.size() != n || py::len(macs) != n ||
        publishers_.size() != n || py::len(records) != n) {
      throw std::invalid_argument("one buffer, offset pair, mac, publisher and record per agent");
    }
    for (size_t i = 0; i < n; ++i) {
      py::bytearray buf = buffers[i].cast<py::bytearray>();
      size_t size = static_cast<size_t>(PyByteArray_GET_SIZE(buf.ptr()));
      const Mac *mac = macs[i].is_none() ? nullptr : macs[i].cast<const Mac *>();
      if (pos_[i] + 16 > size || vel_[i] + 16 > size ||
          (mac != nullptr && size < 4 + mac->digest_size())) {
        throw std::invalid_argument("agent " + std::to_string(i) + ": offsets past its template");
      }
      if (publishers_[i] == 0) {
        throw std::invalid_argument("agent " + std::to_string(i) + ": a null publisher");
      }
      buffers_.push_back(buf);
      macs_.push_back(mac);
      refs_.push_back(macs[i]);
      records_.push_back(records[i]);
    }
  }

  // Agent i's odometry of (sec, nanosec) [s, ns] from row i of p [m] and v [m/s] (N x 2),
  // for every agent i in ids (ascending, as the world sends them).
  void publish(int32_t sec, uint32_t nanosec,
               py::array_t<double, py::array::c_style | py::array::forcecast> p,
               py::array_t<double, py::array::c_style | py::array::forcecast> v,
               const std::vector<size_t> &ids) {
    auto P = p.unchecked<2>();
    auto V = v.unchecked<2>();
    for (size_t i : ids) {
      if (i >= buffers_.size() || static_cast<py::ssize_t>(i) >= P.shape(0) ||
          static_cast<py::ssize_t>(i) >= V.shape(0) || P.shape(1) < 2 || V.shape(1) < 2) {
        throw std::invalid_argument("agent " + std::to_string(i) + ": no such row or template");
      }
      auto *buf = reinterpret_cast<uint8_t *>(PyByteArray_AS_STRING(buffers_[i].ptr()));
      size_t size = static_cast<size_t>(PyByteArray_GET_SIZE(buffers_[i].ptr()));
      double pos[2] = {P(i, 0), P(i, 1)}, vel[2] = {V(i, 0), V(i, 1)};
      std::memcpy(buf + 4, &sec, 4);
      std::memcpy(buf + 8, &nanosec, 4);
      std::memcpy(buf + pos_[i], pos, 16);
      std::memcpy(buf + vel_[i], vel, 16);
      if (macs_[i] != nullptr) {
        macs_[i]->seal_bytes(buf, size);
      }
      send_bytes(reinterpret_cast<const rcl_publisher_t *>(publishers_[i]), buf, size,
                 records_[i]);
    }
  }

 private:
  std::vector<py::bytearray> buffers_;
  std::vector<size_t> pos_, vel_;
  std::vector<const Mac *> macs_;
  std::vector<py::object> refs_;  // keep the Macs alive
  std::vector<uintptr_t> publishers_;
  std::vector<py::object> records_;
};

// --- the world's intake of one agent's commands ----------------------------------------------
// A command (coverage_msgs AuthAccelStamped or AuthTwistStamped: a header, then the linear
// Vector3) taken, its code checked and its stamp and linear x, y read here; one that passes,
// finite, goes to `book` (world_node.book_command, the one the Python callback calls after
// the same checks) without the executor's Python around it. The first that does not (a
// forgery, another encoding, a cut or non-finite one) is handed back with every message after
// it, in order, to the subscription's Python callback, which logs and counts it.
class CommandIntake {
 public:
  CommandIntake(py::object mac, py::object book) : book_(book) {
    if (!mac.is_none()) {
      mac_ = mac.cast<const Mac *>();
      mac_ref_ = mac;
    }
  }

  py::tuple take(uintptr_t pointer, size_t bound) {
    return take_offering(pointer, bound,
                         [this](const uint8_t *p, size_t len) { return run(p, len); });
  }

 private:
  bool run(const uint8_t *p, size_t len) {
    Stamped m;
    if (!read_stamped(p, len, mac_, m)) {
      return false;
    }
    size_t off = align_to(m.off, 8);  // the linear Vector3
    if (off + 24 > m.size) {
      return false;
    }
    double ux = load_f64(m.body + off), uy = load_f64(m.body + off + 8);
    if (!std::isfinite(ux) || !std::isfinite(uy)) {
      return false;
    }
    try {
      book_(m.t_ns, ux, uy);
    } catch (py::error_already_set &) {
      return false;  // the Python callback books it, and logs what it raises
    }
    return true;
  }

  const Mac *mac_ = nullptr;
  py::object mac_ref_;
  py::object book_;
};

}  // namespace

PYBIND11_MODULE(_fast_path, m) {
  m.doc() = "Serialized takes in one call, and the run's keyed BLAKE2b message code.";
  py::class_<Mac>(m, "Mac")
      .def(py::init<py::bytes, py::bytes, size_t>(), py::arg("key"), py::arg("prefix"),
           py::arg("digest_size"),
           "BLAKE2b keyed with key, over prefix and then each message less its mac field.")
      .def_property_readonly("digest_size", &Mac::digest_size, "Bytes of a code [1].")
      .def("code", &Mac::code, py::arg("data"), "The code of data (its mac field excluded).")
      .def("check", &Mac::check, py::arg("data"), "Whether data carries its code.")
      .def("seal", &Mac::seal, py::arg("data"), "Write data's code into its mac field.");
  m.def("take_serialized", &take_serialized, py::arg("pointer"), py::arg("bound"),
        "Up to bound serialized messages of an rcl subscription, and whether more may wait.");
  py::class_<AgentPath>(m, "AgentPath")
      .def(py::init<py::object, py::object, py::bytearray, size_t, int64_t, int64_t, int64_t,
                    int64_t, uintptr_t, py::object, py::object, py::object, py::object>(),
           py::arg("odom_mac"), py::arg("cmd_mac"), py::arg("cmd_buf"), py::arg("linear_offset"),
           py::arg("dt_ns"), py::arg("divider"), py::arg("status_every"),
           py::arg("belief_every"), py::arg("publisher"),
           py::arg("step"), py::arg("record"), py::arg("sync"), py::arg("status"),
           "An agent's plain control steps, odometry in to sealed command out (see the source).")
      .def("arm", &AgentPath::arm, py::arg("k"), py::arg("until_ns"),
           "Run step k and the plain ones after it, stamped before until_ns [ns], here.")
      .def("arm_tiled", &AgentPath::arm_tiled, py::arg("k"), py::arg("until_ns"),
           py::arg("side"), py::arg("half_want"), py::arg("half_keep"), py::arg("boxes"),
           "arm, while the tiles near the position stay those of boxes (tiled radio).")
      .def("disarm", &AgentPath::disarm, "Leave every message to Python.")
      .def_property_readonly("stepped", &AgentPath::stepped, "Steps run here so far [1].")
      .def("take", &AgentPath::take, py::arg("pointer"), py::arg("bound"),
           "Take up to bound odometry messages; the armed steps run, the rest come back.");
  py::class_<CommandIntake>(m, "CommandIntake")
      .def(py::init<py::object, py::object>(), py::arg("mac"), py::arg("book"),
           "One agent's command intake: checked, read and booked by book(t_ns, x, y).")
      .def("take", &CommandIntake::take, py::arg("pointer"), py::arg("bound"),
           "Take up to bound commands; those that pass are booked, the rest come back.");
  py::class_<OdometryFanout>(m, "OdometryFanout")
      .def(py::init<py::list, std::vector<size_t>, std::vector<size_t>, py::list,
                    std::vector<uintptr_t>, py::list>(),
           py::arg("buffers"), py::arg("pos_offsets"), py::arg("vel_offsets"), py::arg("macs"),
           py::arg("publishers"), py::arg("records"),
           "The world's odometry templates, one per agent, patched, sealed and sent per step.")
      .def("publish", &OdometryFanout::publish, py::arg("sec"), py::arg("nanosec"),
           py::arg("p"), py::arg("v"), py::arg("ids"),
           "Send agents ids their odometry of (sec, nanosec) from rows of p and v.");
}
