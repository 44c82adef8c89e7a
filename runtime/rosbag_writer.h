// BagWriter — a ROS bag (format 2.0, uncompressed chunks) written without the ROS libraries: Debian 12's
// librosbag headers pull in ROS 2's pluginlib and do not compile against ROS 1, so russ writes the format itself
// (http://wiki.ros.org/Bags/Format/2.0). Messages arrive already serialised (ROS 1 wire format) with their
// connection's type, MD5 sum and full definition, so this file needs no message headers at all.
//
// Crash safety as `rosbag record` does it: chunks go to `<path>.active` as they fill (each one flushed), the
// connection and chunk indexes and the real file header are written by close(), and only then is the file
// renamed to `<path>`. A bag cut off by a crash stays `.active` (`rosbag reindex` can recover it).
#pragma once

#include <cstdint>
#include <fstream>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace russ::rt {

struct BagConnectionInfo {
  std::string topic;
  std::string datatype;     // "geometry_msgs/PoseStamped"
  std::string md5sum;       // ros::message_traits::MD5Sum
  std::string definition;   // ros::message_traits::Definition (full text, dependencies included)
  bool latching = false;
  std::string callerid = "/russ";
};

class BagWriter {
 public:
  // Opens `<path>.active` for writing; throws Error when it cannot. `chunk_bytes`: flush threshold.
  explicit BagWriter(const std::string& path, size_t chunk_bytes = 768 * 1024);
  ~BagWriter();  // close() if still open (errors swallowed: destructors do not throw)
  BagWriter(const BagWriter&) = delete;
  BagWriter& operator=(const BagWriter&) = delete;

  // One message at time (sec, nsec) on a connection (created at its first use; the same topic with another
  // type is a second connection, as in ROS). Thread-safe.
  void write(const BagConnectionInfo& conn, uint32_t sec, uint32_t nsec, const uint8_t* data, size_t size);
  // Writes the indexes and the header, renames `.active` to the final path. Idempotent.
  void close();

  const std::string& path() const { return path_; }
  uint64_t messages() const { return messages_; }

 private:
  struct Connection {
    uint32_t id;
    BagConnectionInfo info;
  };
  struct IndexEntry {
    uint64_t time;     // sec | nsec << 32 (the bag's on-disk order: sec first, little-endian)
    uint32_t offset;   // in the uncompressed chunk
  };
  struct ChunkInfo {
    uint64_t pos;
    uint64_t start, end;  // as (sec, nsec) pairs packed for comparison: sec << 32 | nsec
    std::map<uint32_t, uint32_t> counts;
  };
  void flush_chunk();
  std::vector<uint8_t> connection_record(const Connection& c) const;

  std::mutex mu_;
  std::string path_, active_;
  std::ofstream out_;
  size_t chunk_bytes_;
  bool open_ = false;
  std::map<std::pair<std::string, std::string>, Connection> connections_;  // (topic, datatype)
  std::vector<const Connection*> by_id_;
  std::vector<uint8_t> chunk_;                                            // records of the open chunk
  std::map<uint32_t, std::vector<IndexEntry>> chunk_index_;
  std::vector<uint32_t> chunk_new_conns_;                                  // first used in the open chunk
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::vector<ChunkInfo> chunks_;
  uint64_t messages_ = 0;
};

}  // namespace russ::rt
