// ROS bag 2.0 writer (see rosbag_writer.h): records are <header_len><header><data_len><data>, a header is
// a sequence of <len>name=value fields; ops 0x02 message, 0x03 bag header, 0x04 index, 0x05 chunk, 0x06 chunk
// info, 0x07 connection.
#include "runtime/rosbag_writer.h"

#include <cstdio>
#include <filesystem>

#include "common/error.h"

namespace russ::rt {

namespace {

constexpr uint8_t kOpMessage = 0x02, kOpBagHeader = 0x03, kOpIndex = 0x04, kOpChunk = 0x05, kOpChunkInfo = 0x06,
                  kOpConnection = 0x07;
constexpr size_t kBagHeaderRecordBytes = 4096;
const char kMagic[] = "#ROSBAG V2.0\n";

void put32(std::vector<uint8_t>& b, uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(uint8_t(v >> (8 * i)));
}
void put64(std::vector<uint8_t>& b, uint64_t v) {
  for (int i = 0; i < 8; ++i) b.push_back(uint8_t(v >> (8 * i)));
}
// Bag time on disk: uint32 sec, uint32 nsec. In memory: sec << 32 | nsec (orders like time).
void put_time(std::vector<uint8_t>& b, uint64_t packed) {
  put32(b, uint32_t(packed >> 32));
  put32(b, uint32_t(packed & 0xffffffffu));
}
std::vector<uint8_t> u32(uint32_t v) {
  std::vector<uint8_t> b;
  put32(b, v);
  return b;
}
std::vector<uint8_t> u64(uint64_t v) {
  std::vector<uint8_t> b;
  put64(b, v);
  return b;
}
std::vector<uint8_t> time_bytes(uint64_t packed) {
  std::vector<uint8_t> b;
  put_time(b, packed);
  return b;
}
std::vector<uint8_t> str(const std::string& s) { return {s.begin(), s.end()}; }

using Fields = std::vector<std::pair<std::string, std::vector<uint8_t>>>;

std::vector<uint8_t> header_bytes(const Fields& fields) {
  std::vector<uint8_t> h;
  for (const auto& [name, value] : fields) {
    put32(h, uint32_t(name.size() + 1 + value.size()));
    h.insert(h.end(), name.begin(), name.end());
    h.push_back('=');
    h.insert(h.end(), value.begin(), value.end());
  }
  return h;
}

void append_record(std::vector<uint8_t>& out, const Fields& fields, const uint8_t* data, size_t size) {
  const std::vector<uint8_t> h = header_bytes(fields);
  put32(out, uint32_t(h.size()));
  out.insert(out.end(), h.begin(), h.end());
  put32(out, uint32_t(size));
  out.insert(out.end(), data, data + size);
}

void append_record(std::vector<uint8_t>& out, const Fields& fields, const std::vector<uint8_t>& data) {
  append_record(out, fields, data.data(), data.size());
}

// The bag header record (op 0x03), padded with spaces to kBagHeaderRecordBytes.
std::vector<uint8_t> bag_header_record(uint64_t index_pos, uint32_t conn_count, uint32_t chunk_count) {
  const std::vector<uint8_t> h =
      header_bytes({{"op", {kOpBagHeader}}, {"index_pos", u64(index_pos)}, {"conn_count", u32(conn_count)}, {"chunk_count", u32(chunk_count)}});
  std::vector<uint8_t> rec;
  put32(rec, uint32_t(h.size()));
  rec.insert(rec.end(), h.begin(), h.end());
  const size_t pad = kBagHeaderRecordBytes - rec.size() - 4;
  put32(rec, uint32_t(pad));
  rec.insert(rec.end(), pad, ' ');
  return rec;
}

}  // namespace

BagWriter::BagWriter(const std::string& path, size_t chunk_bytes) : path_(path), active_(path + ".active"), chunk_bytes_(chunk_bytes) {
  out_.open(active_, std::ios::binary | std::ios::trunc);
  if (!out_) throw Error("cannot write the bag file " + active_);
  out_.write(kMagic, sizeof(kMagic) - 1);
  // The bag header record has a fixed size, so close() can write the index position and counts over it.
  const std::vector<uint8_t> rec = bag_header_record(0, 0, 0);
  out_.write(reinterpret_cast<const char*>(rec.data()), std::streamsize(rec.size()));
  if (!out_) throw Error("cannot write the bag file " + active_);
  open_ = true;
}

BagWriter::~BagWriter() {
  try {
    close();
  } catch (...) {
  }
}

std::vector<uint8_t> BagWriter::connection_record(const Connection& c) const {
  Fields conn_header = {{"topic", str(c.info.topic)},
                        {"type", str(c.info.datatype)},
                        {"md5sum", str(c.info.md5sum)},
                        {"message_definition", str(c.info.definition)},
                        {"callerid", str(c.info.callerid)}};
  if (c.info.latching) conn_header.push_back({"latching", str("1")});
  std::vector<uint8_t> rec;
  append_record(rec, {{"op", {kOpConnection}}, {"conn", u32(c.id)}, {"topic", str(c.info.topic)}}, header_bytes(conn_header));
  return rec;
}

void BagWriter::write(const BagConnectionInfo& info, uint32_t sec, uint32_t nsec, const uint8_t* data, size_t size) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!open_) throw Error("the bag " + path_ + " is closed");
  auto key = std::make_pair(info.topic, info.datatype);
  auto it = connections_.find(key);
  if (it == connections_.end()) {
    it = connections_.emplace(key, Connection{uint32_t(connections_.size()), info}).first;
    by_id_.push_back(&it->second);
    const std::vector<uint8_t> rec = connection_record(it->second);  // first use: inside this chunk
    chunk_.insert(chunk_.end(), rec.begin(), rec.end());
  }
  const uint64_t t = (uint64_t(sec) << 32) | nsec;
  if (chunk_index_.empty()) chunk_start_ = chunk_end_ = t;
  chunk_start_ = std::min(chunk_start_, t);
  chunk_end_ = std::max(chunk_end_, t);
  chunk_index_[it->second.id].push_back({t, uint32_t(chunk_.size())});
  append_record(chunk_, {{"op", {kOpMessage}}, {"conn", u32(it->second.id)}, {"time", time_bytes(t)}}, data, size);
  ++messages_;
  if (chunk_.size() >= chunk_bytes_) flush_chunk();
}

void BagWriter::flush_chunk() {
  if (chunk_.empty()) return;
  ChunkInfo ci;
  ci.pos = uint64_t(out_.tellp());
  ci.start = chunk_start_;
  ci.end = chunk_end_;
  std::vector<uint8_t> rec;
  append_record(rec, {{"op", {kOpChunk}}, {"compression", str("none")}, {"size", u32(uint32_t(chunk_.size()))}}, chunk_);
  for (const auto& [conn, entries] : chunk_index_) {
    std::vector<uint8_t> data;
    for (const IndexEntry& e : entries) {
      put_time(data, e.time);
      put32(data, e.offset);
    }
    append_record(rec, {{"op", {kOpIndex}}, {"ver", u32(1)}, {"conn", u32(conn)}, {"count", u32(uint32_t(entries.size()))}}, data);
    ci.counts[conn] = uint32_t(entries.size());
  }
  out_.write(reinterpret_cast<const char*>(rec.data()), std::streamsize(rec.size()));
  out_.flush();
  if (!out_) throw Error("cannot write the bag file " + active_ + " (disk full?)");
  chunks_.push_back(ci);
  chunk_.clear();
  chunk_index_.clear();
}

void BagWriter::close() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!open_) return;
  open_ = false;
  flush_chunk();
  const uint64_t index_pos = uint64_t(out_.tellp());
  std::vector<uint8_t> rec;
  for (const Connection* c : by_id_) {
    const std::vector<uint8_t> r = connection_record(*c);
    rec.insert(rec.end(), r.begin(), r.end());
  }
  for (const ChunkInfo& ci : chunks_) {
    std::vector<uint8_t> data;
    for (const auto& [conn, count] : ci.counts) {
      put32(data, conn);
      put32(data, count);
    }
    append_record(rec, {{"op", {kOpChunkInfo}}, {"ver", u32(1)}, {"chunk_pos", u64(ci.pos)}, {"start_time", time_bytes(ci.start)},
                        {"end_time", time_bytes(ci.end)}, {"count", u32(uint32_t(ci.counts.size()))}},
                  data);
  }
  out_.write(reinterpret_cast<const char*>(rec.data()), std::streamsize(rec.size()));
  const std::vector<uint8_t> head = bag_header_record(index_pos, uint32_t(by_id_.size()), uint32_t(chunks_.size()));
  out_.seekp(std::streamoff(sizeof(kMagic) - 1));
  out_.write(reinterpret_cast<const char*>(head.data()), std::streamsize(head.size()));
  out_.flush();
  const bool ok = bool(out_);
  out_.close();
  if (!ok) throw Error("cannot write the bag file " + active_ + " (disk full?)");
  std::error_code ec;
  std::filesystem::rename(active_, path_, ec);
  if (ec) throw Error("cannot rename " + active_ + " to " + path_ + ": " + ec.message());
}

}  // namespace russ::rt
