// A fresh directory per test, removed afterwards, for tests that write files.
#ifndef PARSIMONY_TESTS_IO_TEMP_DIR_H_
#define PARSIMONY_TESTS_IO_TEMP_DIR_H_

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace parsimony::io {

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = "parsimony_io_" + std::to_string(::getpid());
    if (info != nullptr)
      name += std::string("_") + info->test_suite_name() + "_" + info->name();
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  std::string path() const { return path_.string(); }
  std::string File(const std::string& name) const {
    return (path_ / name).string();
  }

  // Writes `contents` to `name` in the directory and returns its path.
  std::string Write(const std::string& name,
                    const std::string& contents) const {
    const std::string file = File(name);
    std::ofstream(file, std::ios::binary) << contents;
    return file;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace parsimony::io

#endif  // PARSIMONY_TESTS_IO_TEMP_DIR_H_
