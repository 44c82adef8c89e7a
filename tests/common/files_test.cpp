// Tests for atomic file writes and clear read errors.
#include <gtest/gtest.h>

#include <filesystem>

#include "common/error.h"
#include "common/files.h"

using namespace russ;
namespace fs = std::filesystem;

TEST(Files, AtomicWriteReplacesContentAndLeavesNoTempFiles) {
  const fs::path dir = fs::temp_directory_path() / "russ_files_test";
  fs::remove_all(dir);
  const std::string path = (dir / "sub" / "a.txt").string();
  write_file_atomic(path, "first");
  write_file_atomic(path, "second");
  EXPECT_EQ(read_file(path), "second");
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir / "sub")) {
    (void)e;
    ++n;
  }
  EXPECT_EQ(n, 1u) << "temporary files left behind";
  fs::remove_all(dir);
}

TEST(Files, ReadingAMissingFileNamesIt) {
  try {
    read_file("/nonexistent/russ/file.txt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/russ/file.txt"), std::string::npos);
  }
}
