// Tissue classes of the virtual patient and their acoustic properties (impedance, attenuation, backscatter
// level), from the tissue table in shared/research/us_sim_anchors.md §2.3; backscatter levels are tuned so
// the B-mode reads as in a textbook (bile/urine/blood anechoic, liver mid-grey, renal sinus bright, ...).
#pragma once

#include <cstdint>

namespace russ::sim {

enum class Tissue : uint8_t {
  Outside = 0, Skin, Fat, Muscle, Viscera, Liver, Spleen, Kidney, RenalSinus, PerirenalFat, Bile, Urine,
  Blood, Pancreas, GutWall, GutContent, Bone, Cartilage, Lung, Gas, RecessFat, Count
};

struct TissueProps {
  const char* name;
  double impedance_mrayl;   // acoustic impedance Z
  double atten_db_cm_mhz;   // attenuation α
  double echo_db;           // diffuse backscatter level, dB re full scale (-100: none)
  double heterogeneity_db;  // low-frequency texture amplitude in dB (viscera > liver)
};

const TissueProps& tissue_props(Tissue t);
const char* tissue_name(Tissue t);

}  // namespace russ::sim
