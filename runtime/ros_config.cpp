// The ROS backend's config (configs/ros.json): topic names, frames, timing, bag — read strictly (see ros_backend.h).
#include <cmath>

#include "common/config.h"
#include "runtime/ros_backend.h"

namespace russ::rt {

using nlohmann::json;

namespace {

void read_topic(ConfigReader& r, const std::string& key, std::string& out) {
  r.optional(key, out);
  if (out.empty() || out[0] != '/') r.error(key, "topic '" + text::clip(out) + "' must be a global ROS name starting with '/'");
  for (char c : out)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '/' || c == '_'))
      r.error(key, "topic '" + text::clip(out) + "' has a character ROS names do not allow (letters, digits, '_' and '/' only)");
}

void read_pose(ConfigReader& r, const std::string& key, Pose& out) {
  if (!r.has(key)) return;
  ConfigReader c = r.child(key);
  std::vector<double> p = {out.p.x(), out.p.y(), out.p.z()};
  std::vector<std::vector<double>> R;
  c.optional("p", p);
  c.optional("R", R);
  c.finish();
  if (p.size() != 3) c.error("p", "p must be [x, y, z] in metres");
  for (double v : p)
    if (!std::isfinite(v) || std::fabs(v) > 10) c.error("p", "p must hold finite values within 10 m");
  out.p = Vec3(p[0], p[1], p[2]);
  if (!R.empty()) {
    if (R.size() != 3) c.error("R", "R must be 3 rows of 3");
    Mat3 m;
    for (int i = 0; i < 3; ++i) {
      if (R[size_t(i)].size() != 3) c.error("R", "R must be 3 rows of 3");
      for (int j = 0; j < 3; ++j) m(i, j) = R[size_t(i)][size_t(j)];
    }
    if (!m.allFinite() || (m * m.transpose() - Mat3::Identity()).norm() > 1e-6 || m.determinant() < 0.999)
      c.error("R", "R must be a rotation matrix (orthonormal rows, determinant 1)");
    out.R = m;
  }
}

}  // namespace

void read_config(ConfigReader& r, RosTopics& t) {
  read_topic(r, "state_pose", t.state_pose);
  read_topic(r, "state_wrench", t.state_wrench);
  read_topic(r, "destination_reached", t.destination_reached);
  read_topic(r, "ultrasound_image", t.ultrasound_image);
  read_topic(r, "points", t.points);
  read_topic(r, "patient_answer", t.patient_answer);
  read_topic(r, "patient_status", t.patient_status);
  read_topic(r, "armed_state", t.armed_state);
  read_topic(r, "command_pose", t.command_pose);
  read_topic(r, "command_wrench", t.command_wrench);
  read_topic(r, "command_speed", t.command_speed);
  read_topic(r, "sweep", t.sweep);
  read_topic(r, "ultrasound_trigger", t.ultrasound_trigger);
  read_topic(r, "points_trigger", t.points_trigger);
  read_topic(r, "say", t.say);
  read_topic(r, "patient_status_request", t.patient_status_request);
  read_topic(r, "arm", t.arm);
  read_topic(r, "estop", t.estop);
  read_topic(r, "markers", t.markers);
  read_topic(r, "agent_steps", t.agent_steps);
  read_topic(r, "audit", t.audit);
}

void read_config(ConfigReader& r, RosOptions& o) {
  r.optional("master_uri", o.master_uri);
  if (!o.master_uri.empty() && o.master_uri.rfind("http://", 0) != 0) r.error("master_uri", "master_uri must be http://HOST:PORT (or empty for $ROS_MASTER_URI)");
  r.optional("node_name", o.node_name);
  if (o.node_name.empty()) r.error("node_name", "node_name must not be empty");
  r.optional("base_frame", o.base_frame);
  r.optional("tool_frame", o.tool_frame);
  r.optional("ultrasound_params", o.ultrasound_params);
  if (o.ultrasound_params.empty() || o.ultrasound_params[0] != '/') r.error("ultrasound_params", "ultrasound_params must be a global namespace starting with '/'");
  r.section("topics", o.topics);
  read_pose(r, "camera_in_tool", o.camera_in_tool);
  r.optional("trigger_frames", o.trigger_frames);
  r.optional("stale_s", o.stale_s);
  if (!(o.stale_s > 0 && o.stale_s <= 10)) r.error("stale_s", "stale_s must be in (0, 10] seconds");
  r.optional("lost_s", o.lost_s);
  if (!(o.lost_s >= o.stale_s && o.lost_s <= 600)) r.error("lost_s", "lost_s must be at least stale_s and at most 600 seconds");
  r.optional("connect_timeout_s", o.connect_timeout_s);
  if (!(o.connect_timeout_s > 0 && o.connect_timeout_s <= 600)) r.error("connect_timeout_s", "connect_timeout_s must be in (0, 600]");
  r.optional("reply_timeout_s", o.reply_timeout_s);
  if (!(o.reply_timeout_s > 0 && o.reply_timeout_s <= 600)) r.error("reply_timeout_s", "reply_timeout_s must be in (0, 600]");
  r.optional("bag_path", o.bag_path);
}

RosOptions load_ros_options(const std::string& path) { return load_config<RosOptions>(path); }

json ros_options_to_json(const RosOptions& o) {
  const RosTopics& t = o.topics;
  json R = json::array();
  for (int i = 0; i < 3; ++i) R.push_back({o.camera_in_tool.R(i, 0), o.camera_in_tool.R(i, 1), o.camera_in_tool.R(i, 2)});
  return {{"master_uri", o.master_uri},
          {"node_name", o.node_name},
          {"base_frame", o.base_frame},
          {"tool_frame", o.tool_frame},
          {"ultrasound_params", o.ultrasound_params},
          {"topics",
           {{"state_pose", t.state_pose}, {"state_wrench", t.state_wrench}, {"destination_reached", t.destination_reached},
            {"ultrasound_image", t.ultrasound_image}, {"points", t.points}, {"patient_answer", t.patient_answer},
            {"patient_status", t.patient_status}, {"armed_state", t.armed_state}, {"command_pose", t.command_pose},
            {"command_wrench", t.command_wrench}, {"command_speed", t.command_speed}, {"sweep", t.sweep},
            {"ultrasound_trigger", t.ultrasound_trigger}, {"points_trigger", t.points_trigger}, {"say", t.say},
            {"patient_status_request", t.patient_status_request}, {"arm", t.arm}, {"estop", t.estop}, {"markers", t.markers},
            {"agent_steps", t.agent_steps}, {"audit", t.audit}}},
          {"camera_in_tool", {{"p", {o.camera_in_tool.p.x(), o.camera_in_tool.p.y(), o.camera_in_tool.p.z()}}, {"R", R}}},
          {"trigger_frames", o.trigger_frames},
          {"stale_s", o.stale_s},
          {"lost_s", o.lost_s},
          {"connect_timeout_s", o.connect_timeout_s},
          {"reply_timeout_s", o.reply_timeout_s},
          {"bag_path", o.bag_path}};
}

}  // namespace russ::rt
