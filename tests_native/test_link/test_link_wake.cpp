// What the board may sleep on during an upload: the uploading session takes
// input whatever is buffered, so a sleeping loop wakes for the rest of the
// file. Native host tests (GoogleTest) with the fake streams of link_rig.h.
#include <gtest/gtest.h>

#include <string>

#include "link_rig.h"

TEST(Wake, AnUploadingSessionAlwaysTakesInput) {
  Rig r;
  FakeStream& t = r.connect(0);
  r.auth(t);
  const std::string d(3000, 'a');
  // CRLF: the LF is skipped outside the burst's byte budget, so a burst
  // ends inside a chunk already read
  t.send("put push 3000 00000000\r\n" + d);
  r.service(1);
  ASSERT_TRUE(r.hub.uploading());
  int steps = 0;
  while (r.hub.uploading() && steps < 1000) {
    EXPECT_TRUE(r.hub.takes_input(0)) << "step " << steps << ", " << t.unread() << " bytes unread";
    r.service(1);
    ++steps;
  }
  EXPECT_GT(steps, 1) << "the upload took more than one service";
  EXPECT_FALSE(r.hub.uploading());
  std::vector<std::string> l = t.take_lines();
  bool ready = false;
  for (size_t i = 0; i < l.size(); ++i) ready = ready || l[i].substr(0, 8) == "ok ready";
  EXPECT_TRUE(ready) << l.size() << " lines";
}
