// Hostile robot-side input for the bridge's LineSocket (issue 22): a line nested 60,000 deep, a number beyond a
// double or ill-formed UTF-8 is a broken peer (receive() is false, as for bad JSON), never a crash.
#include <gtest/gtest.h>

#include <sys/socket.h>
#include <unistd.h>

#include <thread>

#include "runtime/bridge.h"

using namespace russ::rt;
using nlohmann::json;

namespace {

// receive() on a socket whose peer wrote `line`.
bool receive_line(const std::string& line, json& msg) {
  int fds[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM, 0, fds) != 0) return false;
  LineSocket sock(fds[0]);
  std::string data = line + "\n";
  size_t off = 0;
  std::thread writer([&] {
    while (off < data.size()) {
      const ssize_t n = ::write(fds[1], data.data() + off, data.size() - off);
      if (n <= 0) break;
      off += size_t(n);
    }
  });
  const bool ok = sock.receive(msg, 5);
  writer.join();
  ::close(fds[1]);
  return ok;
}

}  // namespace

TEST(BridgeHostile, ADeepOrOutOfRangeLineIsABrokenPeerNotACrash) {
  std::string deep;
  for (int i = 0; i < 60000; ++i) deep += "{\"a\":";
  deep += "1";
  for (int i = 0; i < 60000; ++i) deep += "}";
  json msg;
  EXPECT_FALSE(receive_line(deep, msg));
  EXPECT_FALSE(receive_line("{\"id\": 1, \"x\": 1e999}", msg));
  EXPECT_FALSE(receive_line("{\"id\": 1, \"x\": \"\xff\"}", msg));
  EXPECT_FALSE(receive_line("{\"id\": " + std::string(10000, '1') + "}", msg));
  ASSERT_TRUE(receive_line("{\"id\": 1, \"ok\": true}", msg));
  EXPECT_EQ(msg["id"], 1);
}
