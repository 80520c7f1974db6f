// GoogleTest main that also reads --count=N and --seed=S for the random tests.
#include <cstdlib>
#include <cstring>
#include <string>

#include <gtest/gtest.h>

#include "test_support.hpp"

namespace modalbrake::test {
Options& options() {
  static Options o;
  return o;
}
}  // namespace modalbrake::test

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  auto& o = modalbrake::test::options();
  if (const char* c = std::getenv("MODALBRAKE_TEST_COUNT")) o.count = std::atoi(c);
  if (const char* s = std::getenv("MODALBRAKE_TEST_SEED")) o.seed = unsigned(std::atol(s));
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--count=", 8) == 0) o.count = std::atoi(argv[i] + 8);
    if (std::strncmp(argv[i], "--seed=", 7) == 0) o.seed = unsigned(std::atol(argv[i] + 7));
  }
  std::printf("modalbrake random tests: count=%d seed=%u\n", o.count, o.seed);
  return RUN_ALL_TESTS();
}
