// Conversions between russ's robot structs and ROS 1 standard messages, and ROS process set-up shared by the
// backend and the simulated robot node. Internal to the RUSS_WITH_ROS build: only ros_*.cpp include it.
#pragma once

#include <string>
#include <vector>

#include <geometry_msgs/PoseStamped.h>
#include <nav_msgs/Path.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>

#include "agent/interfaces.h"
#include "runtime/rosbag_writer.h"

namespace russ::rt::ros_msgs {

geometry_msgs::Pose to_msg(const Pose& p);
Pose from_msg(const geometry_msgs::Pose& m);

// One row per scan line (height = lines, width = samples), 32FC1, little-endian.
sensor_msgs::Image frame_to_image(const UltrasoundFrame& f, const std::string& frame_id, const ros::Time& stamp);
// Fills lines, samples and data; throws Error naming the field when the image is not what russ expects.
void image_to_frame(const sensor_msgs::Image& img, UltrasoundFrame& f);

// x, y, z as FLOAT64 (exact); reading accepts FLOAT32 or FLOAT64 fields, skips non-finite points.
sensor_msgs::PointCloud2 cloud_to_msg(const PointCloud& pc, const std::string& frame_id, const ros::Time& stamp);
PointCloud cloud_from_msg(const sensor_msgs::PointCloud2& m);

nav_msgs::Path trajectory_to_path(const Trajectory& t, const std::string& frame_id, const ros::Time& stamp);
Trajectory path_to_trajectory(const nav_msgs::Path& p);

// sec << 32 | nsec: a stamp as one comparable key.
inline uint64_t stamp_key(const ros::Time& t) { return (uint64_t(t.sec) << 32) | t.nsec; }

// ros::init once per process (roscpp allows no second init): master from `master_uri` or $ROS_MASTER_URI,
// loopback address when the master is on loopback and neither ROS_IP nor ROS_HOSTNAME is set, no SIGINT
// handler of ROS's own when `own_signals` is false. Throws DeviceLost when no master answers within `timeout_s`.
void init_ros(const std::string& master_uri, const std::string& node_name, bool anonymous, bool own_signals, double timeout_s);

// A message serialised for a bag, with its connection.
template <class M>
void record(BagWriter* bag, const std::string& topic, const M& m, const ros::Time& t, bool latching = false) {
  if (!bag) return;
  const uint32_t n = ros::serialization::serializationLength(m);
  std::vector<uint8_t> buf(n);
  ros::serialization::OStream s(buf.data(), n);
  ros::serialization::serialize(s, m);
  BagConnectionInfo c;
  c.topic = topic;
  c.datatype = ros::message_traits::DataType<M>::value();
  c.md5sum = ros::message_traits::MD5Sum<M>::value();
  c.definition = ros::message_traits::Definition<M>::value();
  c.latching = latching;
  c.callerid = ros::this_node::getName();
  bag->write(c, t.sec, t.nsec, buf.data(), n);
}

}  // namespace russ::rt::ros_msgs
