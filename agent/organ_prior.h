// Anatomical plausibility prior from the population atlas (planner.h Atlas): where an organ can lie in a body
// of the registered size. A point of the registered body is carried into every atlas patient through
// normalised body coordinates (x / a, y / length, z / b), its distance to that patient's organ is measured with
// the organ shifted by the diaphragm for the breathing state, and the median over the population is the prior
// distance. refine_trajectory uses it to reject detections where the organ cannot be (a gallbladder found behind
// the kidney) and to aim its search when nothing was found. Population anatomy only — never the scanned patient.
#pragma once

#include <optional>
#include <string>

#include "agent/planner.h"

namespace russ::rt {

// What the runtime knows about the breathing during a sweep.
enum class BreathState { Free, Held, Mixed };

// Atlas key of a catalog (organ, side): "kidney" + "left" → "kidney_left"; side-less organs keep their name.
std::string atlas_organ_key(const Atlas& atlas, const std::string& organ, const std::string& side);

// Median over the atlas patients of the distance (m) from base-frame point `p` to the organ; nullopt when the
// atlas has no such organ.
std::optional<double> atlas_organ_distance(const Atlas& atlas, const BodyFrame& body, const std::string& key,
                                           const Vec3& p, BreathState breath);

// Expected position (base frame) of the organ's centre: the atlas patients' volume-weighted organ centres,
// respiratory shift included, carried into the registered body and averaged; nullopt without the organ.
std::optional<Vec3> atlas_organ_position(const Atlas& atlas, const BodyFrame& body, const std::string& key,
                                         BreathState breath);

}  // namespace russ::rt
