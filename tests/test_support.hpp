// Helpers shared by the test suites: where the third-party data lives and where tests write.
#pragma once

#include <doctest/doctest.h>

#include <cstdio>
#include <string>
#include <sys/stat.h>

#include "icomp/core/error.hpp"

namespace icomp_test {

inline std::string shared_data_dir() { return ICOMP_SHARED_DATA_DIR; }
inline std::string output_dir() { return ICOMP_TEST_OUTPUT_DIR; }
inline std::string source_dir() { return ICOMP_SOURCE_DIR; }

inline bool path_exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

// True when ../shared/data is present; otherwise prints the skip notice a fresh clone shows.
inline bool have_shared_data() {
  if (path_exists(shared_data_dir() + "/lpsb")) return true;
  MESSAGE("skipped: no ../shared/data");
  return false;
}

// The message of a failed result or Status, "" for a value or success: for
// REQUIRE_MESSAGE(r, error_text(r)), whose message doctest also builds when the check passes (with
// -s), and for checking that an error names what it should.
template <class T>
std::string error_text(const icomp::Expected<T>& result) {
  return result ? std::string() : result.error().message;
}

}  // namespace icomp_test
