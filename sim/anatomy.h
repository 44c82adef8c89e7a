// Organs of the virtual patient and the mapping from the catalog's (organ, side) to them. The organ tag
// travels with every ultrasound sample as ground truth for the success check — never for the tools.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace russ::sim {

enum class Organ : uint8_t {
  None = 0, Liver, Gallbladder, KidneyLeft, KidneyRight, Spleen, Aorta, Ivc, Bladder, Pancreas, LumbarSpine,
  ThoracicSpine, Sacrum, Appendix, PortalVein, IliacRight, IliacLeft, HepatorenalRecess, SplenorenalRecess,
  Stomach, SigmoidColon, Rib, Lung, Bowel, Pelvis, SplenicVein, Muscle, Count
};

const char* organ_name(Organ o);
// The organ a (catalog organ, side) pair names: ("kidney", "right") → KidneyRight; ("common_iliac_artery",
// "left") → IliacLeft. Throws russ::Error naming the catalog values for an unknown organ.
Organ organ_from_catalog(const std::string& organ, const std::string& side);
bool organ_is_bone(Organ o);
// Every catalog organ name the simulator supports (equals tools.json plan_trajectory.organ).
const std::vector<std::string>& catalog_organs();

// Smallest in-plane cross-section (mm²) that counts as "visualised" (shared/research/us_sim_anchors.md §2.6).
double visibility_min_area_mm2(Organ o);

}  // namespace russ::sim
