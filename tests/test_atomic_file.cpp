// Tests of covprop::WriteFileAtomically: the content arrives whole (also in chunks), an
// existing file is replaced, failures throw InputError naming the file and leave neither a
// partial target nor a temporary file, an exception while producing leaves the old file, and
// devices are written in place.

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "covprop/core/atomic_file.hpp"
#include "covprop/core/error.hpp"

namespace covprop {
namespace {

namespace fs = std::filesystem;

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("covprop_atomic_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::vector<std::string> Listing() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_))
      names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  fs::path dir_;
};

TEST_F(AtomicFileTest, WritesAndReplacesWithoutLeavingTemporaries) {
  const std::string path = (dir_ / "out.csv").string();
  WriteFileAtomically(path, std::string("a,b\n1,2\n"));
  EXPECT_EQ(Read(path), "a,b\n1,2\n");
  const std::string binary("x\0y\n", 4);
  WriteFileAtomically(path, binary);
  EXPECT_EQ(Read(path), binary);
  WriteFileAtomically(path, std::string());
  EXPECT_EQ(Read(path), "");
  EXPECT_EQ(Listing(), std::vector<std::string>{"out.csv"});
}

TEST_F(AtomicFileTest, ChunksAreConcatenatedInOrder) {
  const std::string path = (dir_ / "big.txt").string();
  std::string expected;
  WriteFileAtomically(path, [&expected](const FileChunkWriter& write) {
    for (int k = 0; k < 2000; ++k) {
      const std::string line =
          std::to_string(k) + std::string(static_cast<size_t>(k % 97), 'x') + "\n";
      expected += line;
      write(line);
    }
  });
  EXPECT_EQ(Read(path), expected);
  EXPECT_EQ(Listing(), std::vector<std::string>{"big.txt"});
}

TEST_F(AtomicFileTest, ProducerExceptionLeavesTheOldFile) {
  const std::string path = (dir_ / "keep.txt").string();
  WriteFileAtomically(path, std::string("old\n"));
  EXPECT_THROW(WriteFileAtomically(path,
                                   [](const FileChunkWriter& write) {
                                     write("new, partial");
                                     throw std::runtime_error("stop");
                                   }),
               std::runtime_error);
  EXPECT_EQ(Read(path), "old\n");
  EXPECT_EQ(Listing(), std::vector<std::string>{"keep.txt"});
}

TEST_F(AtomicFileTest, FailuresNameTheFileAndLeaveNothing) {
  const std::string missing = (dir_ / "no_such_dir" / "x.txt").string();
  try {
    WriteFileAtomically(missing, std::string("x"));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(missing + ": cannot write: ", 0), 0u) << e.what();
    EXPECT_EQ(e.file(), missing);
  }
  // A directory in the way: the temporary file was written, then removed when rename failed.
  fs::create_directory(dir_ / "sub");
  EXPECT_THROW(WriteFileAtomically((dir_ / "sub").string(), std::string("x")), InputError);
  EXPECT_EQ(Listing(), std::vector<std::string>{"sub"});
  EXPECT_TRUE(fs::is_empty(dir_ / "sub"));
  EXPECT_THROW(WriteFileAtomically("", std::string("x")), InputError);
  EXPECT_THROW(WriteFileAtomically((dir_ / "").string(), std::string("x")), InputError);
}

TEST_F(AtomicFileTest, DevicesAreWrittenInPlace) {
  EXPECT_NO_THROW(WriteFileAtomically("/dev/null", std::string("discarded\n")));
  EXPECT_TRUE(fs::is_character_file("/dev/null"));
}

}  // namespace
}  // namespace covprop
