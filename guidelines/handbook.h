// Handbook — the scanning handbook directory: tools.json (the tool catalog), train/*.yaml and
// heldout/*.yaml (one guideline per file). Loading validates everything; `validate_handbook` collects every
// problem with its file and line instead of stopping at the first.
#pragma once

#include <string>
#include <vector>

#include "guidelines/guideline.h"
#include "reward/catalog.h"

namespace russ {

// Held-out text may not share a word n-gram of this length with training text.
inline constexpr size_t kHeldoutOverlapNgram = 8;

struct Handbook {
  std::string dir;
  ToolCatalog catalog;
  std::vector<Guideline> guidelines;  // train first, then heldout, each sorted by file name

  // Loads and validates; throws russ::Error listing the problems if there are any.
  static Handbook load(const std::string& dir);

  const Guideline* find(const std::string& id) const;
  const Guideline& get(const std::string& id) const;  // throws with a suggestion
  std::vector<const Guideline*> split(const std::string& name) const;  // "train" | "heldout" | "all"
};

struct ValidationReport {
  std::vector<Diagnostic> errors;
  size_t files = 0;
  bool ok() const { return errors.empty(); }
};

// Validates a whole handbook directory (catalog, every guideline, unique ids, held-out vs train overlap).
ValidationReport validate_handbook(const std::string& dir);
// Validates the given guideline files against a handbook's catalog; held-out files are also checked for
// overlap with the handbook's training guidelines (and with training files among `paths`). No paths is an error.
ValidationReport validate_guideline_files(const std::vector<std::string>& paths, const std::string& handbook_dir);

}  // namespace russ
