// The ids key: a repeated ID is refused wherever it repeats, the first one
// included. Native host tests (GoogleTest) of SettingsParser.
#include <gtest/gtest.h>

#include <string>

#include "settings.h"

namespace {
std::string first_error(const std::string& text) {
  Settings s;
  SettingsParser p;
  p.begin(&s);
  p.feed(text.data(), text.size());
  p.finish();
  char line[200];
  for (uint16_t i = 0; i < p.error_count(); ++i) {
    if (p.error(i).severity != SETTINGS_ERROR) continue;
    p.describe(i, line, sizeof(line));
    return line;
  }
  return std::string();
}
}  // namespace

TEST(SettingsIds, TheFirstIdRepeatedIsRefused) {
  EXPECT_EQ("PERSEUS.CFG line 1: ids: ID 1 is given twice (expected four different IDs)", first_error("ids = 1,1,3,4\n"));
  EXPECT_EQ("PERSEUS.CFG line 1: ids: ID 7 is given twice (expected four different IDs)", first_error("ids = 7,2,3,7\n"));
  EXPECT_EQ("", first_error("ids = 7,2,3,4\n"));
}
