// File helpers: whole-file reads with clear errors, and atomic writes (temp file + fsync + rename), so a
// kill at any moment leaves either the old file or the new one, never a torn one.
#pragma once

#include <string>
#include <vector>

namespace russ {

// The whole of a regular file. Anything else (a directory, FIFO, socket or device) is refused at once: the
// file is opened non-blocking and checked with fstat before a byte is read.
std::string read_file(const std::string& path);
// Writes `data` to `path` atomically; creates parent directories.
void write_file_atomic(const std::string& path, const std::string& data);
bool file_exists(const std::string& path);
bool is_directory(const std::string& path);
void make_dirs(const std::string& path);
// Regular files under `dir` (non-recursive) whose names end with one of `exts`, sorted by name.
std::vector<std::string> list_files(const std::string& dir, const std::vector<std::string>& exts);
// Regular files under `dir`, recursively, sorted.
std::vector<std::string> list_files_recursive(const std::string& dir, const std::vector<std::string>& exts);

}  // namespace russ
