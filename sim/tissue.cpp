// Acoustic property table of the simulator's tissues (sources in shared/research/us_sim_anchors.md §2.3).
#include "sim/tissue.h"

namespace russ::sim {

namespace {
// name, Z (MRayl), alpha (dB/cm/MHz), backscatter (dB), texture (dB)
const TissueProps kTable[] = {
    {"outside", 0.0004, 7.5, -100, 0},  // air
    {"skin", 1.99, 0.35, -12, 1},
    {"fat", 1.38, 0.63, -33, 2},
    {"muscle", 1.70, 1.0, -29, 3},
    {"viscera", 1.62, 0.7, -23, 5},
    {"liver", 1.65, 0.5, -27, 1},
    {"spleen", 1.65, 0.5, -25, 1},
    {"kidney", 1.62, 1.0, -34, 1},
    {"renal_sinus", 1.40, 0.63, -13, 2},
    {"perirenal_fat", 1.38, 0.63, -16, 2},
    {"bile", 1.61, 0.05, -100, 0},
    {"urine", 1.52, 0.02, -100, 0},
    {"blood", 1.61, 0.18, -58, 0},
    {"pancreas", 1.64, 0.6, -19, 2},
    {"gut_wall", 1.66, 0.8, -36, 1},
    {"gut_content", 1.55, 0.5, -20, 4},
    {"bone", 7.8, 15.0, -8, 0},
    {"cartilage", 1.85, 1.5, -42, 0},
    {"lung", 0.0004, 40.0, -100, 0},
    {"gas", 0.0004, 40.0, -100, 0},
    {"recess_fat", 1.38, 0.63, -14, 1},
};
static_assert(sizeof(kTable) / sizeof(kTable[0]) == static_cast<int>(Tissue::Count), "tissue table size");
}  // namespace

const TissueProps& tissue_props(Tissue t) { return kTable[static_cast<int>(t)]; }
const char* tissue_name(Tissue t) { return kTable[static_cast<int>(t)].name; }

}  // namespace russ::sim
