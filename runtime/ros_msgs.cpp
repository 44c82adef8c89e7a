// Message conversions and ROS process set-up (see ros_msgs.h).
#include "runtime/ros_msgs.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include <Eigen/Geometry>

#include "common/error.h"

namespace russ::rt::ros_msgs {

geometry_msgs::Pose to_msg(const Pose& p) {
  geometry_msgs::Pose m;
  m.position.x = p.p.x();
  m.position.y = p.p.y();
  m.position.z = p.p.z();
  Eigen::Quaterniond q(p.R);
  q.normalize();
  m.orientation.w = q.w();
  m.orientation.x = q.x();
  m.orientation.y = q.y();
  m.orientation.z = q.z();
  return m;
}

Pose from_msg(const geometry_msgs::Pose& m) {
  Pose p;
  p.p = Vec3(m.position.x, m.position.y, m.position.z);
  Eigen::Quaterniond q(m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z);
  const double n = q.norm();
  if (!std::isfinite(n) || n < 1e-6) throw Error("pose orientation is not a rotation (quaternion norm " + std::to_string(n) + ")");
  if (!p.p.allFinite()) throw Error("pose position is not finite");
  p.R = q.normalized().toRotationMatrix();
  return p;
}

sensor_msgs::Image frame_to_image(const UltrasoundFrame& f, const std::string& frame_id, const ros::Time& stamp) {
  sensor_msgs::Image img;
  img.header.stamp = stamp;
  img.header.frame_id = frame_id;
  img.height = uint32_t(f.lines);
  img.width = uint32_t(f.samples);
  img.encoding = "32FC1";
  img.is_bigendian = 0;
  img.step = img.width * 4;
  img.data.resize(f.data.size() * 4);
  std::memcpy(img.data.data(), f.data.data(), img.data.size());
  return img;
}

void image_to_frame(const sensor_msgs::Image& img, UltrasoundFrame& f) {
  if (img.encoding != "32FC1") throw Error("ultrasound image encoding is '" + img.encoding + "'; russ needs 32FC1 (display values in [0, 1])");
  if (img.is_bigendian) throw Error("ultrasound image is big-endian; russ needs little-endian 32FC1");
  if (img.height < 2 || img.width < 2) throw Error("ultrasound image is " + std::to_string(img.height) + " × " + std::to_string(img.width) + ": too small");
  if (img.step != img.width * 4 || img.data.size() != size_t(img.step) * img.height)
    throw Error("ultrasound image: step " + std::to_string(img.step) + " and " + std::to_string(img.data.size()) +
                " data bytes do not match " + std::to_string(img.height) + " rows × " + std::to_string(img.width) + " × 4");
  f.lines = int(img.height);
  f.samples = int(img.width);
  f.data.resize(size_t(f.lines) * size_t(f.samples));
  std::memcpy(f.data.data(), img.data.data(), img.data.size());
}

sensor_msgs::PointCloud2 cloud_to_msg(const PointCloud& pc, const std::string& frame_id, const ros::Time& stamp) {
  sensor_msgs::PointCloud2 m;
  m.header.stamp = stamp;
  m.header.frame_id = frame_id;
  m.height = 1;
  m.width = uint32_t(pc.points.size());
  const char* names[3] = {"x", "y", "z"};
  for (uint32_t i = 0; i < 3; ++i) {
    sensor_msgs::PointField f;
    f.name = names[i];
    f.offset = 8 * i;
    f.datatype = sensor_msgs::PointField::FLOAT64;
    f.count = 1;
    m.fields.push_back(f);
  }
  m.is_bigendian = false;
  m.point_step = 24;
  m.row_step = m.point_step * m.width;
  m.is_dense = true;
  m.data.resize(size_t(m.row_step));
  for (size_t i = 0; i < pc.points.size(); ++i) {
    const double xyz[3] = {pc.points[i].x(), pc.points[i].y(), pc.points[i].z()};
    std::memcpy(m.data.data() + i * 24, xyz, 24);
  }
  return m;
}

PointCloud cloud_from_msg(const sensor_msgs::PointCloud2& m) {
  if (m.is_bigendian) throw Error("point cloud is big-endian; russ reads little-endian clouds");
  const sensor_msgs::PointField* f[3] = {nullptr, nullptr, nullptr};
  for (const auto& field : m.fields)
    for (int k = 0; k < 3; ++k)
      if (field.name == std::string(1, char('x' + k))) f[k] = &field;
  for (int k = 0; k < 3; ++k) {
    if (!f[k]) throw Error(std::string("point cloud has no '") + char('x' + k) + "' field");
    if (f[k]->datatype != sensor_msgs::PointField::FLOAT32 && f[k]->datatype != sensor_msgs::PointField::FLOAT64)
      throw Error(std::string("point cloud field '") + char('x' + k) + "' is of datatype " + std::to_string(f[k]->datatype) + "; russ reads FLOAT32 (7) or FLOAT64 (8)");
    const uint32_t size = f[k]->datatype == sensor_msgs::PointField::FLOAT64 ? 8 : 4;
    if (f[k]->offset + size > m.point_step) throw Error("point cloud field offsets exceed point_step " + std::to_string(m.point_step));
  }
  const uint64_t n = uint64_t(m.width) * m.height;
  if (uint64_t(m.row_step) < uint64_t(m.width) * m.point_step || uint64_t(m.data.size()) < uint64_t(m.row_step) * m.height)
    throw Error("point cloud: " + std::to_string(m.data.size()) + " data bytes are too few for " + std::to_string(m.height) + " rows of " +
                std::to_string(m.row_step) + " bytes");
  PointCloud pc;
  pc.points.reserve(size_t(n));
  for (uint32_t r = 0; r < m.height; ++r)
    for (uint32_t c = 0; c < m.width; ++c) {
      const uint8_t* base = m.data.data() + size_t(r) * m.row_step + size_t(c) * m.point_step;
      double v[3];
      for (int k = 0; k < 3; ++k) {
        if (f[k]->datatype == sensor_msgs::PointField::FLOAT64) {
          std::memcpy(&v[k], base + f[k]->offset, 8);
        } else {
          float x;
          std::memcpy(&x, base + f[k]->offset, 4);
          v[k] = x;
        }
      }
      if (std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2])) pc.points.emplace_back(v[0], v[1], v[2]);
    }
  return pc;
}

nav_msgs::Path trajectory_to_path(const Trajectory& t, const std::string& frame_id, const ros::Time& stamp) {
  nav_msgs::Path p;
  p.header.stamp = stamp;
  p.header.frame_id = frame_id;
  for (const Waypoint& w : t.waypoints) {
    geometry_msgs::PoseStamped ps;
    ps.header = p.header;
    ps.pose = to_msg(w.pose);
    p.poses.push_back(ps);
  }
  return p;
}

Trajectory path_to_trajectory(const nav_msgs::Path& p) {
  Trajectory t;
  for (const auto& ps : p.poses) {
    Waypoint w;
    w.pose = from_msg(ps.pose);
    w.surface_point = w.pose.p;
    w.normal = -w.pose.R.col(2);
    t.waypoints.push_back(w);
  }
  return t;
}

void init_ros(const std::string& master_uri, const std::string& node_name, bool anonymous, bool own_signals, double timeout_s) {
  static std::mutex mu;
  static std::string connected_uri;
  std::lock_guard<std::mutex> lock(mu);
  std::string uri = master_uri;
  if (uri.empty()) {
    const char* env = std::getenv("ROS_MASTER_URI");
    uri = env ? env : "";
  }
  if (uri.empty()) throw DeviceLost("no ROS master named: set ROS_MASTER_URI or the config's master_uri");
  if (!connected_uri.empty()) {
    if (uri != connected_uri)
      throw Error("this process is already connected to the ROS master " + connected_uri + "; roscpp allows one per process, not " + uri);
  } else {
    ros::M_string remap;
    remap["__master"] = uri;
    const bool loopback = uri.find("://localhost") != std::string::npos || uri.find("://127.") != std::string::npos;
    if (loopback && !std::getenv("ROS_IP") && !std::getenv("ROS_HOSTNAME")) remap["__ip"] = "127.0.0.1";
    uint32_t flags = ros::init_options::NoRosout;
    if (anonymous) flags |= ros::init_options::AnonymousName;
    if (!own_signals) flags |= ros::init_options::NoSigintHandler;
    ros::init(remap, node_name, flags);
    connected_uri = uri;
  }
  ros::master::setRetryTimeout(ros::WallDuration(std::max(0.1, timeout_s)));
  const ros::WallTime until = ros::WallTime::now() + ros::WallDuration(std::max(0.1, timeout_s));
  while (!ros::master::check()) {
    if (ros::WallTime::now() > until) throw DeviceLost("no ROS master answers at " + uri);
    ros::WallDuration(0.05).sleep();
  }
}

}  // namespace russ::rt::ros_msgs
