// Service benchmark: a real `handkin serve` on loopback, measured from this process.
//   - job-status polling: C keep-alive connections (default 64) each sending GET /v1/jobs/{id}
//     back to back for a fixed time; requests/s and latency percentiles;
//   - upload throughput: a large file PUT as a posture's label map, MB/s to "on disk and
//     recorded" (the 200), and the server's peak memory;
//   - uploads of real volumes, validation included (the phantom's 0.38 mm label map and image,
//     gzipped and not), against a plain `gunzip -c` of the same file: each the median of 3,
//     with the server's workers idle in between.
//
//   service_bench [--connections 64] [--seconds 5]
//                 [--upload-mb 512]
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "core/util/statistics.h"
#include "core/volume/volume.h"
#include "tests/support/server_process.h"
#include "tests/support/temp_dir.h"

namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using Clock = std::chrono::steady_clock;

std::string Run(const std::string& command) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  char buffer[4096];
  while (p && fgets(buffer, sizeof buffer, p)) out += buffer;
  if (p) pclose(p);
  while (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}

struct Connection {
  asio::io_context ioc;
  beast::tcp_stream stream{ioc};
  beast::flat_buffer buffer;
  explicit Connection(int port) {
    stream.connect({asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
  }
  template <class Body>
  http::response<http::string_body> Send(http::request<Body>& req) {
    req.set(http::field::host, "127.0.0.1");
    req.keep_alive(true);
    req.prepare_payload();
    http::write(stream, req);
    http::response_parser<http::string_body> parser;
    parser.body_limit(uint64_t{1} << 30);
    http::read(stream, buffer, parser);
    return parser.release();
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"service benchmark"};
  int connections = 64;
  double seconds = 5;
  int upload_mb = 512;
  app.add_option("--connections", connections);
  app.add_option("--seconds", seconds);
  app.add_option("--upload-mb", upload_mb);
  CLI11_PARSE(app, argc, argv);

  // The real server, started as the end-to-end tests start it (tests/support).
  handkin::testing::TempDir dir_holder;
  const std::string dir = dir_holder.path().string();
  const std::string data = dir + "/data";
  const std::string token = handkin::testing::AddUser(data, "bench");
  auto server =
      std::make_unique<handkin::testing::ServerProcess>(data, "--full-validation-limit-mb 64");
  const int port = server->port();
  const pid_t pid = server->pid();
  const std::string auth = "Bearer " + token;

  // A hand and a job to poll (it stays queued: no reference posture uploaded... so make one
  // that fails fast instead: a fit without poses is refused, so a registration with a
  // reference is needed. Polling a job in any state costs the same.)
  Connection setup(port);
  http::request<http::string_body> create{http::verb::post, "/v1/hands", 11};
  create.set(http::field::authorization, auth);
  create.body() = R"({"name": "bench", "reference_posture": "p00"})";
  const std::string hand = nlohmann::json::parse(setup.Send(create).body())["id"];

  // Upload throughput: an uncompressed NIfTI label map of about upload_mb MB.
  handkin::Grid grid;
  const int64_t side = static_cast<int64_t>(std::cbrt(upload_mb * 1e6));
  grid.dims = {side, side, side};
  grid.index_to_scanner = Eigen::Matrix4d::Identity();
  grid.index_to_scanner.topLeftCorner<3, 3>() *= 0.38;
  const std::string big = dir + "/big.nii";
  {
    std::vector<uint8_t> labels(static_cast<size_t>(grid.VoxelCount()), 0);
    labels[side * side * (side / 2) + side * (side / 2) + side / 2] = 4;
    if (!handkin::WriteNifti<uint8_t>(big, grid, labels).ok()) return 1;
  }
  const double bytes = static_cast<double>(std::filesystem::file_size(big));
  const int64_t rss_before = handkin::testing::PeakRssKb(pid);
  // curl as the client (as labs upload), timed to the server's 200: on disk and recorded.
  auto start = Clock::now();
  const std::string code =
      Run(fmt::format("curl -s -o /dev/null -w '%{{http_code}}' -H 'Authorization: {}' -T {} "
                      "http://127.0.0.1:{}/v1/hands/{}/postures/p00/labels",
                      auth, big, port, hand));
  const double upload_s = std::chrono::duration<double>(Clock::now() - start).count();
  const int64_t rss_after = handkin::testing::PeakRssKb(pid);
  std::filesystem::remove(big);

  http::request<http::string_body> reg{http::verb::post, "/v1/hands/" + hand + "/registrations",
                                       11};
  reg.set(http::field::authorization, auth);
  const std::string job = nlohmann::json::parse(setup.Send(reg).body()).value("id", "");
  if (job.empty()) {
    fmt::print(stderr, "no job to poll\n");
    return 1;
  }

  // Polling.
  std::atomic<int64_t> requests{0}, errors{0};
  std::mutex m;
  std::vector<double> latencies_ms;
  std::vector<std::thread> threads;
  const auto until = Clock::now() + std::chrono::duration<double>(seconds);
  for (int c = 0; c < connections; ++c) {
    threads.emplace_back([&] {
      Connection conn(port);
      std::vector<double> mine;
      http::request<http::empty_body> get{http::verb::get, "/v1/jobs/" + job, 11};
      get.set(http::field::authorization, auth);
      while (Clock::now() < until) {
        const auto t0 = Clock::now();
        try {
          if (conn.Send(get).result_int() != 200) ++errors;
        } catch (const std::exception&) {
          ++errors;
          return;
        }
        mine.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        ++requests;
      }
      std::lock_guard lock(m);
      latencies_ms.insert(latencies_ms.end(), mine.begin(), mine.end());
    });
  }
  start = Clock::now();
  for (auto& t : threads) t.join();
  const double poll_s = std::chrono::duration<double>(Clock::now() - start).count();

  // Real volumes: the phantom's reference posture at the paper's 0.38 mm grid.
  Run(
      fmt::format("{} phantom --out {}/ph --postures 1 --no-mocap >/dev/null 2>&1 && gunzip -k "
                  "{}/ph/p00_image.nii.gz",
                  HANDKIN_BINARY, dir, dir));
  struct RealUpload {
    std::string label, file, kind;
    double median_s = 0, megabytes = 0, gunzip_s = 0;
  };
  std::vector<RealUpload> real = {
      {"label map .nii.gz", dir + "/ph/p00_labels.nii.gz", "labels"},
      {"image .nii.gz", dir + "/ph/p00_image.nii.gz", "image"},
      {"image .nii (uncompressed)", dir + "/ph/p00_image.nii", "image"}};
  const auto median_of = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  for (int round = 0; round < 3; ++round) {
    for (RealUpload& u : real) {
      // The ingest job the previous upload queued has the cores: wait for it.
      std::this_thread::sleep_for(std::chrono::seconds(2));
      const auto t0 = Clock::now();
      const std::string status =
          Run(fmt::format("curl -s -o /dev/null -w '%{{http_code}}' -H 'Authorization: {}' -T {} "
                          "http://127.0.0.1:{}/v1/hands/{}/postures/r{}/{}",
                          auth, u.file, port, hand, round, u.kind));
      const double t = std::chrono::duration<double>(Clock::now() - t0).count();
      if (status != "200") fmt::print(stderr, "{}: status {}\n", u.label, status);
      u.megabytes = static_cast<double>(std::filesystem::file_size(u.file)) / 1e6;
      u.median_s += t / 3;  // replaced by the median below
      static std::map<std::string, std::vector<double>> times;
      times[u.label].push_back(t);
      if (round == 2) u.median_s = median_of(times[u.label]);
    }
  }
  for (RealUpload& u : real) {
    if (u.file.size() < 3 || u.file.substr(u.file.size() - 3) != ".gz") continue;
    std::vector<double> t;
    for (int i = 0; i < 3; ++i) {
      const auto t0 = Clock::now();
      Run("gunzip -c " + u.file + " >/dev/null");
      t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    }
    u.gunzip_s = median_of(t);
  }

  server.reset();  // SIGTERM and wait

  const unsigned cores = std::thread::hardware_concurrency();
  fmt::print("service: handkin serve on loopback, {} cores, client in the same machine\n", cores);
  fmt::print("{:<52} {:>12}  {}\n", "figure", "value", "target");
  fmt::print("{:<52} {:>10.0f}/s  >= 5000/s\n",
             fmt::format("job polling, {} keep-alive connections", connections),
             static_cast<double>(requests) / poll_s);
  fmt::print("{:<52} {:>9.2f} ms\n", "  latency median", handkin::Percentile(latencies_ms, 0.5));
  fmt::print("{:<52} {:>9.2f} ms\n", "  latency 99th percentile",
             handkin::Percentile(latencies_ms, 0.99));
  fmt::print("{:<52} {:>12}\n", "  errors", errors.load());
  fmt::print(
      "{:<52} {:>8.0f} MB/s  >= 100 MB/s\n",
      fmt::format("upload {:.0f} MB to disk and recorded (curl, status {})", bytes / 1e6, code),
      bytes / 1e6 / upload_s);
  fmt::print("{:<52} {:>9.0f} MB\n", "  server peak memory during the upload",
             static_cast<double>(std::max(rss_after, rss_before)) / 1024);
  for (const RealUpload& u : real) {
    fmt::print("{:<52} {:>8.3f} s   {:.0f} MB/s{}\n",
               fmt::format("upload {} ({:.1f} MB), validated", u.label, u.megabytes), u.median_s,
               u.megabytes / u.median_s,
               u.gunzip_s > 0 ? fmt::format(", {:.2f} x gunzip -c ({:.3f} s; target <= 1.5)",
                                            u.median_s / u.gunzip_s, u.gunzip_s)
                              : std::string(", target >= 200 MB/s"));
  }
  return 0;
}
