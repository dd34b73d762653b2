// The HTTP edge against clients that misbehave: nothing of a body is read before the route
// and the credentials are known, a trickled upload is cut, connections are capped, and slow
// validations leave the service responsive.
#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <chrono>
#include <filesystem>
#include <future>
#include <thread>

#include "core/volume/volume.h"
#include "tests/support/server_process.h"
#include "tests/support/temp_dir.h"
#include "tests/support/volumes.h"

namespace handkin {
namespace {

namespace asio = boost::asio;
using testing::ServerProcess;
using Clock = std::chrono::steady_clock;

// A raw connection: what a hostile client writes, byte for byte.
class RawClient {
 public:
  explicit RawClient(int port) : socket_(ioc_) {
    socket_.connect({asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
  }
  void Write(const std::string& bytes) { asio::write(socket_, asio::buffer(bytes)); }
  // Everything until the server closes (or `seconds` pass).
  std::string ReadAll(double seconds = 10) {
    std::string out;
    const auto until = Clock::now() + std::chrono::duration<double>(seconds);
    socket_.non_blocking(true);
    char buf[4096];
    while (Clock::now() < until) {
      boost::system::error_code ec;
      const size_t n = socket_.read_some(asio::buffer(buf), ec);
      if (ec == asio::error::would_block) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        continue;
      }
      if (ec) break;
      out.append(buf, n);
    }
    return out;
  }

 private:
  asio::io_context ioc_;
  asio::ip::tcp::socket socket_;
};

int StatusOf(const std::string& response) {
  return response.size() > 12 ? std::atoi(response.c_str() + 9) : 0;
}

class HttpEdge : public ::testing::Test {
 protected:
  void Start(const std::string& extra = "") {
    data_ = dir_.File("data");
    server_ = std::make_unique<ServerProcess>(data_, extra);
    token_ = testing::AddUser(data_, "alice");
  }
  bool TmpIsEmpty() const { return std::filesystem::is_empty(data_ + "/tmp"); }
  std::string CreateHand() {
    return server_->Request("POST", "/v1/hands", token_, R"({"name": "h"})").Json().value("id", "");
  }

  testing::TempDir dir_;
  std::string data_, token_;
  std::unique_ptr<ServerProcess> server_;
};

TEST_F(HttpEdge, AnUploadWithoutATokenIsRefusedBeforeItsBodyIsRead) {
  Start();
  RawClient c(server_->port());
  // 200 MiB announced, 1 KiB sent: the answer must not wait for the rest.
  c.Write("PUT /v1/hands/h/postures/p01/labels HTTP/1.1\r\nHost: x\r\nContent-Length: " +
          std::to_string(200 << 20) + "\r\n\r\n" + std::string(1024, 'x'));
  const auto start = Clock::now();
  const std::string response = c.ReadAll(5);
  EXPECT_EQ(StatusOf(response), 401) << response;
  EXPECT_NE(response.find("application/problem+json"), std::string::npos);
  EXPECT_NE(response.find("token-missing"), std::string::npos);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 3.0);
  EXPECT_TRUE(TmpIsEmpty()) << "the body was written to DATA/tmp";
}

TEST_F(HttpEdge, NoHundredContinueBeforeAuthentication) {
  Start();
  RawClient c(server_->port());
  c.Write(
      "PUT /v1/hands/h/postures/p01/labels HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer "
      "wrong\r\nExpect: 100-continue\r\nContent-Length: 1000000\r\n\r\n");
  const std::string response = c.ReadAll(3);
  EXPECT_EQ(response.find("100 Continue"), std::string::npos) << response;
  EXPECT_EQ(StatusOf(response), 401) << response;
  // An unknown route with a body: 404 without reading it.
  RawClient d(server_->port());
  d.Write(
      "PUT /v1/nowhere HTTP/1.1\r\nHost: x\r\nExpect: 100-continue\r\nContent-Length: "
      "1000000\r\n\r\n");
  const std::string missing = d.ReadAll(3);
  EXPECT_EQ(missing.find("100 Continue"), std::string::npos) << missing;
  EXPECT_EQ(StatusOf(missing), 404) << missing;
  // With a good token the client is told to go on.
  RawClient e(server_->port());
  e.Write("PUT /v1/hands/h/postures/p01/labels HTTP/1.1\r\nHost: x\r\nAuthorization: bearer " +
          token_ + "\r\nExpect: 100-continue\r\nContent-Length: 4\r\n\r\n");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  e.Write("abcd");
  const std::string go_on = e.ReadAll(3);
  EXPECT_NE(go_on.find("100 Continue"), std::string::npos) << go_on;
  EXPECT_NE(go_on.find("hand-not-found"), std::string::npos)
      << "a lower-case 'bearer' scheme is accepted (RFC 9110): " << go_on;
  EXPECT_TRUE(TmpIsEmpty());
}

TEST_F(HttpEdge, ATrickledUploadIsCut) {
  Start("--min-upload-rate-kbps 64 --upload-rate-window 2");
  const std::string hand = CreateHand();
  RawClient c(server_->port());
  c.Write("PUT /v1/hands/" + hand + "/postures/p01/labels HTTP/1.1\r\nHost: x\r\nAuthorization: " +
          "Bearer " + token_ + "\r\nContent-Length: 1000000\r\n\r\n");
  const auto start = Clock::now();
  std::string response;
  // 100 bytes every 200 ms: 0.5 KiB/s, far under 64.
  for (int i = 0; i < 40 && response.empty(); ++i) {
    boost::system::error_code ec;
    try {
      c.Write(std::string(100, 'x'));
    } catch (const std::exception&) {
      break;  // the server closed
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  response = c.ReadAll(5);
  const double waited = std::chrono::duration<double>(Clock::now() - start).count();
  EXPECT_EQ(StatusOf(response), 408) << response;
  EXPECT_NE(response.find("upload-too-slow"), std::string::npos) << response;
  EXPECT_LT(waited, 8.0);
  EXPECT_TRUE(TmpIsEmpty()) << "the partial upload was kept";
  EXPECT_EQ(server_->Request("GET", "/healthz").status, 200);
}

TEST_F(HttpEdge, ConnectionsBeyondTheCapAreTurnedAwayWith503) {
  Start("--max-connections 4");
  std::vector<std::unique_ptr<RawClient>> idle;
  for (int i = 0; i < 4; ++i) idle.push_back(std::make_unique<RawClient>(server_->port()));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  RawClient extra(server_->port());
  extra.Write("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  const std::string response = extra.ReadAll(3);
  EXPECT_EQ(StatusOf(response), 503) << response;
  EXPECT_NE(response.find("server-busy"), std::string::npos);
  EXPECT_NE(response.find("Retry-After"), std::string::npos);
  idle.clear();  // the idle ones leave: service resumes
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(server_->Request("GET", "/healthz").status, 200);
}

TEST_F(HttpEdge, OneClientCannotHoldEveryConnection) {
  Start("--max-connections 64 --max-connections-per-client 3");
  std::vector<std::unique_ptr<RawClient>> idle;
  for (int i = 0; i < 3; ++i) idle.push_back(std::make_unique<RawClient>(server_->port()));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  RawClient fourth(server_->port());
  fourth.Write("GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n");
  const std::string response = fourth.ReadAll(3);
  EXPECT_EQ(StatusOf(response), 503) << response;
  EXPECT_NE(response.find("from one address"), std::string::npos) << response;
}

TEST_F(HttpEdge, AMalformedChunkedBodyIsAnswered) {
  Start();
  RawClient c(server_->port());
  c.Write("POST /v1/hands HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + token_ +
          "\r\nTransfer-Encoding: chunked\r\nContent-Type: "
          "application/json\r\n\r\nzz\r\n{}\r\n0\r\n\r\n");
  const std::string response = c.ReadAll(3);
  EXPECT_EQ(StatusOf(response), 400) << response;
  EXPECT_NE(response.find("http-malformed"), std::string::npos) << response;
}

TEST_F(HttpEdge, HealthAndPollsStayFastWhileUploadsValidate) {
  Start("--handler-threads 4");
  const std::string hand = CreateHand();
  // Four large label maps (uint16, 40 MB each) validated at once on the handler threads.
  const Grid grid = testing::ObliqueGrid({400, 320, 160});
  std::vector<uint16_t> values(static_cast<size_t>(grid.VoxelCount()), 0);
  for (size_t i = 0; i < values.size(); i += 97) values[i] = 1;
  const std::string file = dir_.File("big.nii");
  ASSERT_TRUE(WriteNifti<uint16_t>(file, grid, values).ok());
  std::vector<std::future<int>> uploads;
  for (int i = 0; i < 4; ++i) {
    uploads.push_back(std::async(std::launch::async, [&, i] {
      return server_
          ->Upload("/v1/hands/" + hand + "/postures/p0" + std::to_string(i) + "/labels", token_,
                   file)
          .status;
    }));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  double worst = 0;
  int polls = 0;
  while (polls < 200) {
    bool all_done = true;
    for (auto& u : uploads)
      all_done &= u.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
    if (all_done) break;
    const auto start = Clock::now();
    EXPECT_EQ(server_->Request("GET", "/healthz").status, 200);
    EXPECT_EQ(server_->Request("GET", "/v1/hands/" + hand, token_).status, 200);
    worst = std::max(worst, std::chrono::duration<double>(Clock::now() - start).count());
    ++polls;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  for (auto& u : uploads) EXPECT_EQ(u.get(), 200);
  std::printf("health + status poll while 4 uploads validated: worst %.1f ms over %d polls\n",
              worst * 1000, polls);
  EXPECT_GT(polls, 0);
  // Both requests together. The figure (printed; tens of ms on 2 cores) is the benchmark's
  // business; the test asserts the behaviour: no poll waits for a validation (which took
  // seconds when validations ran on the I/O threads), with room for a loaded CI machine.
  EXPECT_LT(worst, 0.5);
}

}  // namespace
}  // namespace handkin
