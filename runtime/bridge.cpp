// The JSON-lines bridge client and the wire encodings (see bridge.h, docs/bridge.md).
#include "runtime/bridge.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cerrno>
#include <cstring>

#include "common/json_util.h"

namespace russ::rt {

using nlohmann::json;

namespace {

json vec_json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

Vec3 vec_from(const json& j, const char* what) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    fail(std::string("bridge message: ") + what + " must be an array of 3 numbers");
  return Vec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
}

const json& field(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) fail(std::string("bridge message: missing \"") + key + "\"");
  return j[key];
}

double num(const json& j, const char* key) {
  const json& v = field(j, key);
  if (!v.is_number()) fail(std::string("bridge message: \"") + key + "\" must be a number");
  return v.get<double>();
}

const char* kB64 = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

}  // namespace

std::string base64_encode(const std::string& in) {
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += kB64[(v >> s) & 63];
  }
  if (i < in.size()) {
    uint32_t v = uint8_t(in[i]) << 16;
    if (i + 1 < in.size()) v |= uint8_t(in[i + 1]) << 8;
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += i + 1 < in.size() ? kB64[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string base64_decode(const std::string& in) {
  int8_t table[256];
  std::memset(table, -1, sizeof table);
  for (int i = 0; i < 64; ++i) table[uint8_t(kB64[i])] = int8_t(i);
  std::string out;
  out.reserve(in.size() / 4 * 3);
  uint32_t acc = 0;
  int bits = 0;
  for (char c : in) {
    if (c == '=') break;
    const int8_t v = table[uint8_t(c)];
    if (v < 0) fail("bridge message: bad base64 character");
    acc = (acc << 6) | uint32_t(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += char((acc >> bits) & 0xFF);
    }
  }
  return out;
}

json pose_to_json(const Pose& p) {
  json R = json::array();
  for (int r = 0; r < 3; ++r) R.push_back(json::array({p.R(r, 0), p.R(r, 1), p.R(r, 2)}));
  return {{"p", vec_json(p.p)}, {"R", R}};
}

Pose pose_from_json(const json& j) {
  Pose p;
  p.p = vec_from(field(j, "p"), "pose.p");
  const json& R = field(j, "R");
  if (!R.is_array() || R.size() != 3) fail("bridge message: pose.R must be 3 rows of 3 numbers");
  for (int r = 0; r < 3; ++r) p.R.row(r) = vec_from(R[r], "pose.R row").transpose();
  return p;
}

json trajectory_to_json(const Trajectory& t) {
  json a = json::array();
  for (const Waypoint& w : t.waypoints)
    a.push_back({{"pose", pose_to_json(w.pose)}, {"surface_point", vec_json(w.surface_point)}, {"normal", vec_json(w.normal)}});
  return a;
}

Trajectory trajectory_from_json(const json& j) {
  if (!j.is_array()) fail("bridge message: trajectory must be an array of waypoints");
  Trajectory t;
  for (const json& w : j)
    t.waypoints.push_back({pose_from_json(field(w, "pose")), vec_from(field(w, "surface_point"), "surface_point"),
                           vec_from(field(w, "normal"), "normal")});
  return t;
}

json frame_to_json(const UltrasoundFrame& f) {
  const std::string bytes(reinterpret_cast<const char*>(f.data.data()), f.data.size() * sizeof(float));
  return {{"lines", f.lines}, {"samples", f.samples}, {"fov_rad", f.fov_rad}, {"radius_m", f.radius_m},
          {"depth_m", f.depth_m}, {"data", base64_encode(bytes)}, {"probe_pose", pose_to_json(f.probe_pose)},
          {"time_s", f.time_s}, {"force_n", f.force_n}, {"frame_id", f.id}};
}

UltrasoundFrame frame_from_json(const json& j) {
  UltrasoundFrame f;
  f.lines = int(num(j, "lines"));
  f.samples = int(num(j, "samples"));
  f.fov_rad = num(j, "fov_rad");
  f.radius_m = num(j, "radius_m");
  f.depth_m = num(j, "depth_m");
  const std::string bytes = base64_decode(field(j, "data").get<std::string>());
  if (f.lines <= 0 || f.samples <= 0 || bytes.size() != size_t(f.lines) * f.samples * sizeof(float))
    fail("bridge message: frame data does not hold lines x samples float32 values");
  f.data.resize(size_t(f.lines) * f.samples);
  std::memcpy(f.data.data(), bytes.data(), bytes.size());
  f.probe_pose = pose_from_json(field(j, "probe_pose"));
  f.time_s = num(j, "time_s");
  f.force_n = num(j, "force_n");
  f.id = long(num(j, "frame_id"));
  return f;
}

json cloud_to_json(const PointCloud& c) {
  std::string bytes(c.points.size() * 3 * sizeof(double), '\0');
  for (size_t i = 0; i < c.points.size(); ++i) std::memcpy(&bytes[i * 3 * sizeof(double)], c.points[i].data(), 3 * sizeof(double));
  return {{"points", base64_encode(bytes)}, {"count", c.points.size()}};
}

PointCloud cloud_from_json(const json& j) {
  const std::string bytes = base64_decode(field(j, "points").get<std::string>());
  if (bytes.size() % (3 * sizeof(double)) != 0) fail("bridge message: points is not a whole number of float64 xyz triples");
  PointCloud c;
  c.points.resize(bytes.size() / (3 * sizeof(double)));
  for (size_t i = 0; i < c.points.size(); ++i) std::memcpy(c.points[i].data(), &bytes[i * 3 * sizeof(double)], 3 * sizeof(double));
  return c;
}

// ---- LineSocket ----

LineSocket::~LineSocket() { close(); }

void LineSocket::reset(int fd) {
  close();
  buf_.clear();
  fd_ = fd;
}

void LineSocket::close() {
  const int fd = fd_.exchange(-1);
  if (fd >= 0) {
    ::shutdown(fd, SHUT_RDWR);
    ::close(fd);
  }
}

int LineSocket::connect_tcp(const std::string& host, int port, double timeout_s) {
  addrinfo hints{}, *res = nullptr;
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  if (getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res) != 0 || !res)
    throw DeviceLost("cannot resolve the bridge host '" + host + "'");
  int fd = -1;
  std::string why = "no address";
  for (addrinfo* a = res; a; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    const int flags = fcntl(fd, F_GETFL, 0);
    fcntl(fd, F_SETFL, flags | O_NONBLOCK);
    int rc = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (rc < 0 && errno == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      rc = ::poll(&p, 1, int(timeout_s * 1000)) == 1 ? 0 : -1;
      int err = 0;
      socklen_t len = sizeof err;
      if (rc == 0 && (getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) < 0 || err != 0)) {
        rc = -1;
        errno = err;
      }
    }
    if (rc == 0) {
      fcntl(fd, F_SETFL, flags);
      const int one = 1;
      setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      break;
    }
    why = std::strerror(errno);
    ::close(fd);
    fd = -1;
  }
  freeaddrinfo(res);
  if (fd < 0) throw DeviceLost("cannot connect to the robot bridge at " + host + ":" + std::to_string(port) + " (" + why + ")");
  return fd;
}

int LineSocket::listen_tcp(const std::string& host, int& port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) fail(std::string("socket: ") + std::strerror(errno));
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(uint16_t(port));
  if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) fail("not an IPv4 address: " + host);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0 || ::listen(fd, 4) < 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    fail("cannot listen on " + host + ":" + std::to_string(port) + ": " + why);
  }
  socklen_t len = sizeof addr;
  getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  port = ntohs(addr.sin_port);
  return fd;
}

bool LineSocket::send(const json& msg) {
  const std::string line = msg.dump() + "\n";
  std::lock_guard<std::mutex> lock(write_mu_);
  const int fd = fd_;
  if (fd < 0) return false;
  size_t off = 0;
  while (off < line.size()) {
    const ssize_t n = ::send(fd, line.data() + off, line.size() - off, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    off += size_t(n);
  }
  return true;
}

bool LineSocket::receive(json& msg, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s < 0 ? 1e9 : timeout_s);
  for (;;) {
    const size_t nl = buf_.find('\n');
    if (nl != std::string::npos) {
      const std::string line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      if (line.empty() || line == "\r") continue;
      std::string why;  // deep nesting, numbers beyond a double, bad UTF-8: a broken peer, like bad JSON
      if (!json_try_parse(line, msg, why)) return false;
      return msg.is_object();
    }
    const int fd = fd_;
    if (fd < 0) return false;
    const double left_ms = std::chrono::duration<double, std::milli>(deadline - std::chrono::steady_clock::now()).count();
    if (left_ms <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    const int rc = ::poll(&p, 1, int(std::min(left_ms, 200.0)) + 1);
    if (rc < 0 && errno == EINTR) continue;
    if (rc < 0) return false;
    if (rc == 0) continue;
    char chunk[65536];
    const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    buf_.append(chunk, size_t(n));
    if (buf_.size() > kMaxBridgeLineBytes) return false;  // no line is ever this long
  }
}

// ---- BridgeBackend ----

BridgeBackend::BridgeBackend(const BridgeOptions& opt) : opt_(opt) {
  sock_.reset(LineSocket::connect_tcp(opt.host, opt.port, opt.connect_timeout_s));
  hello_ = request("hello", {{"protocol", kBridgeProtocol}});
  if (hello_.value("protocol", "") != kBridgeProtocol)
    throw DeviceLost("the robot bridge speaks protocol '" + hello_.value("protocol", "?") + "', not " + kBridgeProtocol);
}

BridgeBackend::~BridgeBackend() {
  if (!lost_ && sock_.open()) {
    if (armed_) sock_.send({{"op", "stop"}});
    sock_.send({{"op", "bye"}});
  }
  sock_.close();
}

void BridgeBackend::lose(const std::string& why) const {
  if (!lost_.exchange(true)) lost_reason_ = why;
  sock_.close();
  throw DeviceLost("robot bridge connection lost: " + lost_reason_);
}

json BridgeBackend::wait_reply(long id) const {
  for (;;) {
    json m;
    if (!sock_.receive(m, opt_.reply_timeout_s))
      lose(sock_.open() ? "no reply within " + std::to_string(int(opt_.reply_timeout_s)) + " s" : "connection closed");
    if (m.contains("id") && m["id"].is_number_integer() && m["id"].get<long>() == id && !m.contains("event")) return m;
    // Stale replies and unsolicited events are skipped.
  }
}

json BridgeBackend::request(const std::string& op, json payload) const {
  if (lost_) throw DeviceLost("robot bridge connection lost: " + lost_reason_);
  const long id = next_id_++;
  payload["id"] = id;
  payload["op"] = op;
  if (!sock_.send(payload)) lose("send failed");
  json r = wait_reply(id);
  if (!r.value("ok", false)) {
    if (op == "move_to" || op == "follow" || op == "arm") return r;  // refusals are motion results, not losses
    throw DeviceLost("the robot failed '" + op + "': " + r.value("error", std::string("no reason given")));
  }
  return r;
}

void BridgeBackend::arm() {
  if (stopped_) fail("the robot was emergency-stopped (" + stop_reason() + "); start a new session to arm it again");
  const json r = request("arm", json::object());
  if (!r.value("ok", false)) fail("the robot refused to arm: " + r.value("error", std::string("no reason given")));
  armed_ = true;
}

void BridgeBackend::emergency_stop(const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(stop_mu_);
    if (stop_reason_.empty()) stop_reason_ = reason;
  }
  stopped_ = true;
  armed_ = false;
  sock_.send({{"op", "stop"}, {"reason", reason}});
}

std::string BridgeBackend::stop_reason() const {
  std::lock_guard<std::mutex> lock(stop_mu_);
  return stop_reason_;
}

void BridgeBackend::disconnect() {
  lost_ = true;
  lost_reason_ = "closed by russ";
  sock_.close();
}

std::optional<MotionResult> BridgeBackend::motion_gate() const {
  if (lost_) throw DeviceLost("robot bridge connection lost: " + lost_reason_);
  if (stopped_) return MotionResult{false, "The robot is emergency-stopped (" + stop_reason() + "); nothing was moved."};
  if (!armed_) return MotionResult{false, "The robot is not armed; nothing was moved (the operator must arm it first)."};
  return std::nullopt;
}

Pose BridgeBackend::pose() const { return pose_from_json(request("state", json::object()).at("pose")); }

double BridgeBackend::measured_force_n() const { return request("state", json::object()).at("force_n").get<double>(); }

MotionResult BridgeBackend::move_to(const Pose& target, double speed_mm_s) {
  if (auto refused = motion_gate()) return *refused;
  ++motion_sent_;
  const json r = request("move_to", {{"pose", pose_to_json(target)}, {"speed_mm_s", speed_mm_s}});
  if (!r.value("ok", false)) return {false, "The robot refused the move: " + r.value("error", std::string("no reason")) + "."};
  return {};
}

MotionResult BridgeBackend::follow(const Trajectory& traj, double speed_mm_s, double force_n,
                                   const std::function<void(size_t)>& at_waypoint) {
  if (auto refused = motion_gate()) return *refused;
  if (lost_) throw DeviceLost("robot bridge connection lost: " + lost_reason_);
  ++motion_sent_;
  const long id = next_id_++;
  if (!sock_.send({{"id", id}, {"op", "follow"}, {"trajectory", trajectory_to_json(traj)}, {"speed_mm_s", speed_mm_s},
                   {"force_n", force_n}}))
    lose("send failed");
  for (;;) {
    json m;
    if (!sock_.receive(m, opt_.reply_timeout_s))
      lose(sock_.open() ? "no message within " + std::to_string(int(opt_.reply_timeout_s)) + " s during a sweep" : "connection closed during a sweep");
    if (!m.contains("id") || !m["id"].is_number_integer() || m["id"].get<long>() != id) continue;
    if (m.value("event", "") == "waypoint") {
      const size_t index = m.at("index").get<size_t>();
      if (at_waypoint) at_waypoint(index);
      if (stopped_) continue;  // `stop` went out already; wait for the robot's final reply
      if (lost_) throw DeviceLost("robot bridge connection lost: " + lost_reason_);
      if (!sock_.send({{"id", id}, {"op", "continue"}})) lose("send failed");
      continue;
    }
    if (!m.value("ok", false))
      return {false, "The sweep was stopped by the robot: " + m.value("error", std::string("no reason")) + "."};
    return {};
  }
}

PointCloud BridgeBackend::capture() { return cloud_from_json(request("capture", json::object())); }

Pose BridgeBackend::camera_pose() const { return pose_from_json(request("camera_pose", json::object()).at("pose")); }

UltrasoundFrame BridgeBackend::acquire() { return frame_from_json(request("acquire", json::object())); }

PatientAnswer BridgeBackend::say(const std::string& instruction, const std::string& message, double duration_s) {
  const json r = request("say", {{"instruction", instruction}, {"message", message}, {"duration_s", duration_s}});
  return {r.value("complied", false), r.value("breath_held", false), r.value("position", std::string()), r.value("words", std::string())};
}

PatientStatus BridgeBackend::status() {
  const json r = request("patient_status", json::object());
  return {r.value("breath_held", false), r.value("moved", false)};
}

}  // namespace russ::rt
