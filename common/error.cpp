// Formatting of russ::Error messages ("file:line:col (pointer): what. hint").
#include "common/error.h"

namespace russ {

std::string Location::str() const {
  std::string s = file;
  if (line > 0) {
    s += ":" + std::to_string(line);
    if (column > 0) s += ":" + std::to_string(column);
  }
  if (!pointer.empty()) s += (s.empty() ? "" : " ") + std::string("(") + pointer + ")";
  return s;
}

static std::string compose(const Location& where, const std::string& what, const std::string& hint) {
  std::string s;
  const std::string loc = where.str();
  if (!loc.empty()) s = loc + ": ";
  s += what;
  if (!hint.empty()) s += " — " + hint;
  return s;
}

Error::Error(const std::string& what) : std::runtime_error(what), bare_(what) {}

Error::Error(const Location& where, const std::string& what, const std::string& hint)
    : std::runtime_error(compose(where, what, hint)), where_(where), bare_(what) {}

void fail(const std::string& what) { throw Error(what); }
void fail(const std::string& what, const std::string& hint) { throw Error(Location{}, what, hint); }

void fail(const Location& where, const std::string& what, const std::string& hint) {
  throw Error(where, what, hint);
}

}  // namespace russ
