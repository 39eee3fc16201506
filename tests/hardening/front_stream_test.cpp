// The connection's stream (server/front_stream.h) alone, over a socket pair: the bytes its
// buffer holds beyond the connection's allowance come from the BufferBudget it is given, and
// all of them go back when the stream ends.
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>

#include <gtest/gtest.h>

#include "server/front_stream.h"
#include "server_process.h"

namespace pdeface::server::testing {
namespace {

using namespace std::chrono_literals;

// Lends at most `limit` bytes and counts what it has lent.
class CountingBudget final : public BufferBudget {
 public:
  explicit CountingBudget(size_t limit) : limit_(limit) {}
  bool take(size_t bytes) override {
    if (lent_ + bytes > limit_) return false;
    lent_ += bytes;
    return true;
  }
  void give(size_t bytes) override { lent_ -= bytes; }
  size_t lent() const { return lent_; }

 private:
  size_t limit_, lent_ = 0;
};

// A request head of about 8 KB: four times the connection's allowance.
const std::string kHead = "GET / HTTP/1.1\r\nHost: x\r\nX-Pad: " + std::string(8000, 'a') + "\r\n\r\n";

// Reads kHead, sent whole on a fresh socket pair, through a stream over `budget`; `held`: the
// bytes the stream holds of the budget once the head is read.
FrontStream::Head read_head_with(CountingBudget& budget, std::string& head, size_t& held) {
  int fds[2];
  EXPECT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, fds), 0);
  EXPECT_TRUE(send_all(fds[1], kHead));
  FrontLimits limits;
  limits.request_timeout = 5s;
  FrontConnection conn;
  conn.sock = fds[0];
  stream_events() = StreamEvents{};
  FrontStream::Head got;
  {
    FrontStream stream(fds[0], limits, budget, conn);
    got = stream.read_head(head);
    held = budget.lent();
  }
  ::close(fds[0]);
  ::close(fds[1]);
  return got;
}

TEST(FrontStream, AHeadOverTheAllowanceIsReadOnTheBudgetAndGivenBack) {
  CountingBudget budget(64u << 10);
  std::string head;
  size_t held = 0;
  EXPECT_EQ(read_head_with(budget, head, held), FrontStream::Head::kOk);
  EXPECT_EQ(head, kHead);
  EXPECT_GE(held, kHead.size() - FrontLimits{}.connection_allowance)
      << "the buffer holds the head beyond its allowance outside the budget";
  EXPECT_EQ(budget.lent(), 0u) << "the stream kept budget bytes after it ended";
}

TEST(FrontStream, AHeadOverTheAllowanceIsRefusedWhenTheBudgetIsSpent) {
  CountingBudget spent(0);
  std::string head;
  size_t held = 0;
  EXPECT_EQ(read_head_with(spent, head, held), FrontStream::Head::kBusy);
  EXPECT_TRUE(stream_events().buffers_full);
  EXPECT_EQ(spent.lent(), 0u);
}

}  // namespace
}  // namespace pdeface::server::testing
