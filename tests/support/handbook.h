// The built-in handbook (guidelines/handbook), loaded once per test binary — the fixture most test suites share.
#pragma once

#include "guidelines/handbook.h"

namespace russ::testing {

inline const Handbook& default_handbook() {
  static const Handbook hb = Handbook::load(RUSS_DEFAULT_HANDBOOK);
  return hb;
}

}  // namespace russ::testing
