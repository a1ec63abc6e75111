// Test main shared by every test executable: glog to stderr, gtest flags.
#include <glog/logging.h>
#include <gtest/gtest.h>

int main(int argc, char** argv) {
  google::InitGoogleLogging(argv[0]);
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = 1;  // warnings and up; tests that expect INFO set it.
  testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
