// The doctest main of icomp_tests. ctest runs one suite per test through a --source-file filter;
// a filter that matches nothing (a renamed file, a typo) fails instead of passing with nothing run.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdio>
#include <cstring>

#include "test_support.hpp"

namespace {

constexpr int kSkipped = 77;  // ctest's SKIP_RETURN_CODE for these tests
int test_cases_selected = -1;  // set once the run ends; -1 when it did not run (--help, --list-…)

struct SelectionListener : doctest::IReporter {
  explicit SelectionListener(const doctest::ContextOptions&) {}
  void report_query(const doctest::QueryData&) override {}
  void test_run_start() override {}
  void test_run_end(const doctest::TestRunStats& stats) override {
    test_cases_selected = static_cast<int>(stats.numTestCasesPassingFilters);
  }
  void test_case_start(const doctest::TestCaseData&) override {}
  void test_case_reenter(const doctest::TestCaseData&) override {}
  void test_case_end(const doctest::CurrentTestCaseStats&) override {}
  void test_case_exception(const doctest::TestCaseException&) override {}
  void subcase_start(const doctest::SubcaseSignature&) override {}
  void subcase_end() override {}
  void log_assert(const doctest::AssertData&) override {}
  void log_message(const doctest::MessageData&) override {}
  void test_case_skipped(const doctest::TestCaseData&) override {}
};

REGISTER_LISTENER("selection", 1, SelectionListener);

}  // namespace

int main(int argc, char** argv) {
  // The cases of the "data" suite read ../shared/data; where it is absent they are reported as
  // skipped (ctest's SKIP_RETURN_CODE), not as passed.
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--test-suite=data") == 0 && !icomp_test::path_exists(icomp_test::shared_data_dir() + "/lpsb")) {
      std::printf("skipped: no %s\n", icomp_test::shared_data_dir().c_str());
      return kSkipped;
    }
  doctest::Context context(argc, argv);
  const int result = context.run();
  if (context.shouldExit() || result != 0) return result;
  if (test_cases_selected == 0) {
    std::fprintf(stderr, "no test case matches the filters given\n");
    return 1;
  }
  return result;
}
