// russ::Error — the one exception type: every message says what went wrong, where (file:line, JSON pointer)
// and, when we know, what to do about it. Command-line front ends catch it and print it; nothing else does.
#pragma once

#include <stdexcept>
#include <string>

namespace russ {

// Where in an input something is: a file, optionally a 1-based line/column and a JSON pointer.
struct Location {
  std::string file;
  int line = 0;
  int column = 0;
  std::string pointer;  // RFC 6901 JSON pointer into the document, "" for the whole document

  // "file:12:5 (/steps/3/tool)" — omits parts that are unknown.
  std::string str() const;
};

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what);
  Error(const Location& where, const std::string& what, const std::string& hint = "");

  const Location& where() const { return where_; }
  const std::string& bare_message() const { return bare_; }

 private:
  Location where_;
  std::string bare_;
};

[[noreturn]] void fail(const std::string& what);
[[noreturn]] void fail(const std::string& what, const std::string& hint);
[[noreturn]] void fail(const Location& where, const std::string& what, const std::string& hint = "");

}  // namespace russ
