// The bag merge's per-message work (swarm_tools/bag_merge.py): the MCAP records of a run's parts
// scanned, their messages merged in receive-time order, and written as the chunks and message
// indexes of one rosbag2 MCAP file. Pure: no rcl.
//
// In Python a merged message cost about 9 us (a record walked by a generator, a heap merge of
// generators, the record packed into a BytesIO, its index entry appended, and the index packed
// again at the chunk's close): 24 us per agent-step of the paper mission, most of the
// recording's CPU. The records are the MCAP specification's (mcap.dev); the layout written is
// rosbags 0.11.9's McapWriter's, which bag_merge.py's Python path and its tests hold to.
#include <pybind11/pybind11.h>

#include <cstdint>
#include <cstring>
#include <queue>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace py = pybind11;

namespace {

constexpr size_t kHead = 9;     // op (1) and body length (8)
constexpr size_t kMsgHead = 22;  // channel (2), sequence (4), log time (8), publish time (8)
constexpr int kCut = -2;         // scan: a record runs past the end of the buffer
constexpr int kEnd = -1;         // scan: the buffer's records all read

template <typename T>
T load(const uint8_t *p) {
  T v;
  std::memcpy(&v, p, sizeof v);  // little-endian on every host this builds for
  return v;
}

template <typename T>
void put(std::string &out, T v) {
  out.append(reinterpret_cast<const char *>(&v), sizeof v);
}

struct Message {
  uint64_t log;   // receive time [ns]
  uint16_t cid;   // the merged bag's channel id
  uint32_t buf;   // which buffer holds it
  size_t data;    // offset of its data in that buffer
  size_t len;     // bytes of data
};

struct Span {
  const uint8_t *p;
  size_t len;
};

Span span_of(const py::buffer_info &b) {
  if (b.ndim != 1 || b.itemsize != 1) {
    throw std::invalid_argument("expected a flat buffer of bytes");
  }
  return {static_cast<const uint8_t *>(b.ptr), static_cast<size_t>(b.size)};
}

// What one merged chunk holds, as rosbags' close_chunk writes it.
struct Chunk {
  std::string records;          // its Message records (after any records already pending)
  uint64_t start = UINT64_MAX >> 1;  // rosbags' 2**63 - 1 before the first message
  uint64_t end = 0;
  std::vector<uint16_t> order;  // channels in the order of their first message in the chunk
  std::vector<std::string> index;  // per channel of order: (log time, offset) pairs
};

class Merge {
 public:
  // Keep a buffer (a part's bytes, a chunk's decompressed records) alive for the merge; its id.
  uint32_t add_buffer(py::buffer b) {
    py::buffer_info info = b.request();
    spans_.push_back(span_of(info));
    held_.push_back(std::move(b));
    return static_cast<uint32_t>(spans_.size() - 1);
  }

  // A new stream: one file's messages in file order (its rank breaks receive-time ties).
  uint32_t add_stream() {
    streams_.emplace_back();
    return static_cast<uint32_t>(streams_.size() - 1);
  }

  // Walk buffer buf's records from off to end, appending each message whose channel lookup
  // maps to a merged channel (lookup: 65536 little-endian int32, -1 = not kept) to stream; stop
  // at the first record that is not a message. Returns (offset after that record, its op, its
  // body's start and end), op -1 at the end of the records, -2 at a cut record (one that runs
  // past end, or a message too short for its fields).
  py::tuple scan(uint32_t stream, uint32_t buf, size_t off, size_t end, py::buffer lookup) {
    py::buffer_info lk = lookup.request();
    if (lk.ndim != 1 || lk.itemsize != 4 || lk.size != 65536) {
      throw std::invalid_argument("lookup: expected 65536 int32, one per channel id");
    }
    if (stream >= streams_.size() || buf >= spans_.size()) {
      throw std::out_of_range("no such stream or buffer");
    }
    const auto *map = static_cast<const int32_t *>(lk.ptr);
    const Span s = spans_[buf];
    if (end > s.len || off > end) {
      throw std::out_of_range("scan range outside the buffer");
    }
    std::vector<Message> &out = streams_[stream];
    while (off + kHead <= end) {
      const uint8_t op = s.p[off];
      const uint64_t n = load<uint64_t>(s.p + off + 1);
      const size_t body = off + kHead;
      if (n > end - body) {
        return py::make_tuple(off, kCut, 0, 0);
      }
      const size_t stop = body + n;
      if (op != 0x05) {
        return py::make_tuple(stop, static_cast<int>(op), body, stop);
      }
      if (n < kMsgHead) {
        return py::make_tuple(off, kCut, 0, 0);
      }
      const int32_t cid = map[load<uint16_t>(s.p + body)];
      if (cid >= 0) {
        out.push_back({load<uint64_t>(s.p + body + 6), static_cast<uint16_t>(cid), buf,
                       body + kMsgHead, n - kMsgHead});
      }
      off = stop;
    }
    return py::make_tuple(off, off == end ? kEnd : kCut, 0, 0);
  }

  // The streams merged as heapq.merge merges (log time, rank) heads, written as chunks: a chunk
  // closes after the message that takes its records past chunk_bytes (the first starts with
  // first_bytes already pending: the schema and channel records). Returns a list of chunks,
  // (records, start, end, [(channel, index bytes)]), and per channel its message count.
  py::tuple write(size_t first_bytes, size_t chunk_bytes) {
    using Head = std::tuple<uint64_t, uint32_t>;  // (log time, stream)
    std::priority_queue<Head, std::vector<Head>, std::greater<Head>> heap;
    std::vector<size_t> at(streams_.size(), 0);
    for (uint32_t k = 0; k < streams_.size(); ++k) {
      if (!streams_[k].empty()) {
        heap.emplace(streams_[k][0].log, k);
      }
    }
    std::vector<Chunk> chunks(1);
    chunks.back().records.reserve(chunk_bytes + 4096);
    std::vector<int64_t> counts(65536, 0);
    std::vector<int32_t> slot(65536, -1);  // channel -> its place in the chunk's order
    size_t pending = first_bytes;
    while (!heap.empty()) {
      const uint32_t k = std::get<1>(heap.top());
      heap.pop();
      const Message &m = streams_[k][at[k]];
      if (++at[k] < streams_[k].size()) {
        heap.emplace(streams_[k][at[k]].log, k);
      }
      Chunk &c = chunks.back();
      if (slot[m.cid] < 0) {
        slot[m.cid] = static_cast<int32_t>(c.order.size());
        c.order.push_back(m.cid);
        c.index.emplace_back();
      }
      std::string &idx = c.index[slot[m.cid]];
      put<uint64_t>(idx, m.log);
      put<uint64_t>(idx, pending + c.records.size());
      c.records.push_back('\x05');
      put<uint64_t>(c.records, kMsgHead + m.len);
      put<uint16_t>(c.records, m.cid);
      put<uint32_t>(c.records, 0);
      put<uint64_t>(c.records, m.log);
      put<uint64_t>(c.records, m.log);
      c.records.append(reinterpret_cast<const char *>(spans_[m.buf].p + m.data), m.len);
      c.start = std::min(c.start, m.log);
      c.end = std::max(c.end, m.log);
      ++counts[m.cid];
      if (pending + c.records.size() > chunk_bytes) {
        for (uint16_t cid : c.order) {
          slot[cid] = -1;
        }
        chunks.emplace_back();
        chunks.back().records.reserve(chunk_bytes + 4096);
        pending = 0;
      }
    }
    if (chunks.back().order.empty()) {
      chunks.pop_back();  // nothing after the last close
    }
    py::list out;
    for (Chunk &c : chunks) {
      py::list index;
      for (size_t i = 0; i < c.order.size(); ++i) {
        index.append(py::make_tuple(c.order[i], py::bytes(c.index[i])));
      }
      out.append(py::make_tuple(py::bytes(c.records), c.start, c.end, index));
    }
    py::dict per_channel;
    for (size_t cid = 0; cid < counts.size(); ++cid) {
      if (counts[cid] > 0) {
        per_channel[py::int_(cid)] = counts[cid];
      }
    }
    return py::make_tuple(out, per_channel);
  }

 private:
  std::vector<Span> spans_;
  std::vector<py::buffer> held_;
  std::vector<std::vector<Message>> streams_;
};

}  // namespace

PYBIND11_MODULE(_bag_merge, m) {
  m.doc() = "MCAP parts scanned, merged in receive-time order and written as rosbag2 chunks.";
  py::class_<Merge>(m, "Merge")
      .def(py::init<>())
      .def("add_buffer", &Merge::add_buffer, py::arg("data"),
           "Keep a buffer of MCAP records alive for the merge; its id.")
      .def("add_stream", &Merge::add_stream, "A new stream (one file); its rank.")
      .def("scan", &Merge::scan, py::arg("stream"), py::arg("buffer"), py::arg("offset"),
           py::arg("end"), py::arg("lookup"),
           "File a buffer's messages up to its next other record: (next, op, start, end).")
      .def("write", &Merge::write, py::arg("first_bytes"), py::arg("chunk_bytes"),
           "The merged messages as chunks, and each channel's count.");
}
