// Organ names, catalog mapping and visibility thresholds of the virtual patient.
#include "sim/anatomy.h"

#include "common/error.h"
#include "common/text.h"

namespace russ::sim {

const char* organ_name(Organ o) {
  static const char* names[] = {"none", "liver", "gallbladder", "kidney_left", "kidney_right", "spleen", "aorta",
                                "ivc", "bladder", "pancreas", "lumbar_spine", "thoracic_spine", "sacrum",
                                "appendix", "portal_vein", "common_iliac_artery_right", "common_iliac_artery_left",
                                "hepatorenal_recess", "splenorenal_recess", "stomach", "sigmoid_colon", "rib", "lung",
                                "bowel", "pelvis", "splenic_vein", "muscle"};
  static_assert(sizeof(names) / sizeof(names[0]) == static_cast<int>(Organ::Count), "organ names");
  return names[static_cast<int>(o)];
}

const std::vector<std::string>& catalog_organs() {
  static const std::vector<std::string> v = {"gallbladder", "liver", "kidney", "spleen", "aorta", "ivc", "bladder",
                                             "pancreas", "lumbar_spine", "thoracic_spine", "sacrum", "appendix",
                                             "portal_vein", "common_iliac_artery", "hepatorenal_recess",
                                             "splenorenal_recess", "stomach", "sigmoid_colon"};
  return v;
}

Organ organ_from_catalog(const std::string& organ, const std::string& side) {
  if (organ == "kidney") return side == "left" ? Organ::KidneyLeft : Organ::KidneyRight;
  if (organ == "common_iliac_artery") return side == "left" ? Organ::IliacLeft : Organ::IliacRight;
  static const std::pair<const char*, Organ> table[] = {
      {"gallbladder", Organ::Gallbladder}, {"liver", Organ::Liver}, {"spleen", Organ::Spleen},
      {"aorta", Organ::Aorta}, {"ivc", Organ::Ivc}, {"bladder", Organ::Bladder}, {"pancreas", Organ::Pancreas},
      {"lumbar_spine", Organ::LumbarSpine}, {"thoracic_spine", Organ::ThoracicSpine}, {"sacrum", Organ::Sacrum},
      {"appendix", Organ::Appendix}, {"portal_vein", Organ::PortalVein},
      {"hepatorenal_recess", Organ::HepatorenalRecess}, {"splenorenal_recess", Organ::SplenorenalRecess},
      {"stomach", Organ::Stomach}, {"sigmoid_colon", Organ::SigmoidColon}};
  for (const auto& [name, o] : table)
    if (organ == name) return o;
  fail("unknown organ '" + organ + "' for the simulator", text::did_you_mean(organ, catalog_organs()));
}

bool organ_is_bone(Organ o) { return o == Organ::LumbarSpine || o == Organ::ThoracicSpine || o == Organ::Sacrum; }

double visibility_min_area_mm2(Organ o) {
  switch (o) {
    case Organ::Liver: return 1500;
    case Organ::KidneyLeft: case Organ::KidneyRight: return 600;
    case Organ::Spleen: return 600;
    case Organ::Bladder: return 800;
    case Organ::Gallbladder: return 200;
    case Organ::Aorta: case Organ::Ivc: return 120;
    case Organ::Pancreas: case Organ::Stomach: case Organ::SigmoidColon: return 120;
    case Organ::PortalVein: case Organ::IliacLeft: case Organ::IliacRight: return 50;
    case Organ::HepatorenalRecess: case Organ::SplenorenalRecess: return 30;
    case Organ::Appendix: return 15;
    case Organ::LumbarSpine: case Organ::ThoracicSpine: case Organ::Sacrum: return 10;
    default: return 100;
  }
}

}  // namespace russ::sim
