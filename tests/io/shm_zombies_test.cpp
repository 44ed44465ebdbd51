// RemoveZombieShmSegments on a folder laid out as Fast DDS lays out /dev/shm: a segment is removed
// exactly when no process holds its lock file and the lock is old enough, whoever held it before.
#include "lib/io/shm_zombies.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

namespace relume::io {
namespace {

namespace fs = std::filesystem;

fs::path Fresh(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("relume_shm_zombies_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A segment of `bytes` and its lock file, both last written `age_s` ago.
void MakeSegment(const fs::path& dir, const std::string& name, size_t bytes, double age_s) {
  std::ofstream(dir / name) << std::string(bytes, 'x');
  std::ofstream(dir / (name + "_el"));
  const auto when =
      fs::file_time_type::clock::now() - std::chrono::duration_cast<fs::file_time_type::duration>(
                                             std::chrono::duration<double>(age_s));
  fs::last_write_time(dir / name, when);
  fs::last_write_time(dir / (name + "_el"), when);
}

bool Has(const fs::path& dir, const std::string& name) {
  return fs::exists(dir / name) && fs::exists(dir / (name + "_el"));
}

TEST(ShmZombies, AnUnlockedOldSegmentGoesAndAHeldOneStays) {
  const fs::path dir = Fresh("held");
  MakeSegment(dir, "fastrtps_0123456789abcdef", 4096, 3600);
  MakeSegment(dir, "fastrtps_fedcba9876543210", 1000, 3600);
  // Held through another open file description, as the owner's is: flock conflicts between
  // descriptions even within one process.
  const int held = ::open((dir / "fastrtps_fedcba9876543210_el").c_str(), O_RDONLY);
  ASSERT_GE(held, 0);
  ASSERT_EQ(::flock(held, LOCK_EX | LOCK_NB), 0);
  const ShmZombies z = RemoveZombieShmSegments(dir.string(), 10);
  EXPECT_EQ(z.segments, 1);
  EXPECT_EQ(z.bytes, 4096u);
  EXPECT_EQ(z.skipped, 0);
  EXPECT_FALSE(fs::exists(dir / "fastrtps_0123456789abcdef"));
  EXPECT_FALSE(fs::exists(dir / "fastrtps_0123456789abcdef_el"));
  EXPECT_TRUE(Has(dir, "fastrtps_fedcba9876543210"));
  ::close(held);
  // Its owner gone, it goes too.
  EXPECT_EQ(RemoveZombieShmSegments(dir.string(), 10).segments, 1);
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(ShmZombies, ASegmentStaysWhileItsOwnerLivesAndGoesOnceItIsKilled) {
  const fs::path dir = Fresh("killed");
  MakeSegment(dir, "fastrtps_aaaaaaaabbbbbbbb", 512, 3600);
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    const int fd = ::open((dir / "fastrtps_aaaaaaaabbbbbbbb_el").c_str(), O_RDONLY);
    const char ok = fd >= 0 && ::flock(fd, LOCK_EX) == 0 ? 1 : 0;
    (void)!::write(ready[1], &ok, 1);
    ::pause();  // until killed
    ::_exit(0);
  }
  char ok = 0;
  ASSERT_EQ(::read(ready[0], &ok, 1), 1);
  ASSERT_EQ(ok, 1);
  EXPECT_EQ(RemoveZombieShmSegments(dir.string(), 10).segments, 0);
  EXPECT_TRUE(Has(dir, "fastrtps_aaaaaaaabbbbbbbb"));
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  const ShmZombies z = RemoveZombieShmSegments(dir.string(), 10);
  EXPECT_EQ(z.segments, 1);
  EXPECT_EQ(z.bytes, 512u);
  EXPECT_TRUE(fs::is_empty(dir));
  ::close(ready[0]);
  ::close(ready[1]);
}

TEST(ShmZombies, AYoungLockAndOtherFilesAreLeftAlone) {
  const fs::path dir = Fresh("others");
  MakeSegment(dir, "fastrtps_0000000011111111", 64, 1);  // a participant starting now
  // Ports, whose files every participant of a domain shares, and names that are not segments.
  MakeSegment(dir, "fastrtps_port18660", 64, 3600);
  MakeSegment(dir, "fastrtps_0123456789ABCDEF", 64, 3600);
  MakeSegment(dir, "fastrtps_0123456789abcde", 64, 3600);
  MakeSegment(dir, "fastrtps_0123456789abcdef0", 64, 3600);
  MakeSegment(dir, "other_0123456789abcdef", 64, 3600);
  std::ofstream(dir / "sem.fastrtps_port18660_mutex");
  const ShmZombies z = RemoveZombieShmSegments(dir.string(), 10);
  EXPECT_EQ(z.segments, 0);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 13);
  EXPECT_EQ(io::Describe(z), "");
  // Old enough, the first goes.
  EXPECT_EQ(RemoveZombieShmSegments(dir.string(), 0.5).segments, 1);
  EXPECT_FALSE(fs::exists(dir / "fastrtps_0000000011111111"));
}

TEST(ShmZombies, AMissingFolderRemovesNothing) {
  const ShmZombies z = RemoveZombieShmSegments("/nonexistent/relume_shm", 0);
  EXPECT_EQ(z.segments, 0);
  EXPECT_EQ(z.skipped, 0);
}

TEST(ShmZombies, WhatANodeSays) {
  EXPECT_EQ(Describe({.segments = 2, .bytes = 67'159'104, .skipped = 0}),
            "removed 2 shared-memory segments (67 MB) that dead DDS processes left in /dev/shm");
  EXPECT_EQ(Describe({.segments = 0, .bytes = 0, .skipped = 1}),
            "could not remove 1 that dead DDS processes left in /dev/shm");
}

}  // namespace
}  // namespace relume::io
