#include "core/progress_line.h"

#include <algorithm>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

namespace fr {
namespace {

std::string Contents(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  for (int c; (c = std::fgetc(f)) != EOF;) s.push_back(static_cast<char>(c));
  return s;
}

// Piped or redirected: a line per interval and the last one, not a line per step.
TEST(ProgressLineTest, ALogGetsTheLastLineNotOnePerStep) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    ProgressLine p("fuse", 300, f, /*terminal=*/false, /*log_interval_s=*/3600);
    for (int i = 1; i <= 300; ++i) p.Update(i, "frame " + std::to_string(i));
    EXPECT_EQ(p.lines_written(), 1);
    p.Update(300);  // after the end: nothing more
    EXPECT_EQ(p.lines_written(), 1);
  }
  const std::string s = Contents(f);
  EXPECT_EQ(s, "fuse: 300/300 frame 300, 0 s\n");
  std::fclose(f);
}

TEST(ProgressLineTest, ALogWithAShortIntervalGetsIntermediateLines) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  ProgressLine p("bench", 3, f, false, /*log_interval_s=*/0.0);
  p.Update(1);
  p.Update(2);
  p.Update(3);
  const std::string s = Contents(f);
  EXPECT_EQ(p.lines_written(), 3);
  EXPECT_NE(s.find("bench: 1/3, 0 s, ETA"), std::string::npos) << s;
  EXPECT_EQ(s.find('\r'), std::string::npos);
  std::fclose(f);
}

// A terminal: rewritten in place (carriage return, clear to the end of the line), ended by one
// newline.
TEST(ProgressLineTest, ATerminalLineIsRewrittenInPlace) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  ProgressLine p("fuse", 1000, f, /*terminal=*/true);
  for (int i = 1; i <= 1000; ++i) p.Update(i);
  const std::string s = Contents(f);
  EXPECT_GE(p.lines_written(), 1);
  EXPECT_LT(p.lines_written(), 100) << "at most ten writes a second";
  EXPECT_EQ(s.front(), '\r');
  EXPECT_EQ(s.back(), '\n');
  EXPECT_EQ(std::count(s.begin(), s.end(), '\n'), 1);
  EXPECT_NE(s.find("fuse: 1000/1000"), std::string::npos);
  std::fclose(f);
}

}  // namespace
}  // namespace fr
