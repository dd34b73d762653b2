#include "tests/support/server_process.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <chrono>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "tests/support/temp_dir.h"

namespace handkin::testing {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;

template <class Body>
HttpResult Send(int port, http::request<Body>& req) {
  asio::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.connect(asio::ip::tcp::endpoint(asio::ip::make_address("127.0.0.1"),
                                         static_cast<unsigned short>(port)));
  req.set(http::field::host, "127.0.0.1");
  req.prepare_payload();
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(uint64_t{1} << 32);
  http::read(stream, buffer, parser);
  HttpResult r;
  r.status = static_cast<int>(parser.get().result_int());
  for (const auto& f : parser.get()) {
    std::string name(f.name_string());
    for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    r.headers[name] = std::string(f.value());
  }
  r.body = parser.get().body();
  beast::error_code ec;
  stream.socket().shutdown(asio::ip::tcp::socket::shutdown_both, ec);
  return r;
}

}  // namespace

nlohmann::json HttpResult::Json() const {
  return nlohmann::json::parse(body, nullptr, false);
}

ServerProcess::ServerProcess(std::string data_dir, std::string extra_args)
    : data_dir_(std::move(data_dir)) {
  const std::string log = data_dir_ + ".serve.out";
  const std::string command = std::string("exec ") + HANDKIN_BINARY +
                              " serve --listen 127.0.0.1:0 --data " + data_dir_ + " " + extra_args +
                              " >" + log + " 2>" + data_dir_ + ".serve.err";
  pid_ = fork();
  if (pid_ == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  for (int i = 0; i < 200 && port_ == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::ifstream f(log);
    std::string line;
    while (std::getline(f, line)) {
      const auto at = line.find("http://127.0.0.1:");
      if (at != std::string::npos) port_ = std::atoi(line.c_str() + at + 17);
    }
  }
  if (port_ == 0)
    throw std::runtime_error("handkin serve did not start: " + ReadFile(data_dir_ + ".serve.err"));
}

ServerProcess::~ServerProcess() {
  if (pid_ > 0) Terminate();
}

void ServerProcess::Kill() {
  ::kill(pid_, SIGKILL);
  waitpid(pid_, nullptr, 0);
  pid_ = -1;
}

int ServerProcess::Terminate() {
  ::kill(pid_, SIGTERM);
  int status = 0;
  waitpid(pid_, &status, 0);
  pid_ = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

HttpResult HttpRequest(int port, const std::string& method, const std::string& target,
                       const std::string& token, const std::string& body,
                       const std::string& content_type) {
  http::request<http::string_body> req{http::string_to_verb(method), target, 11};
  if (!token.empty()) req.set(http::field::authorization, "Bearer " + token);
  if (!body.empty()) req.set(http::field::content_type, content_type);
  req.body() = body;
  return Send(port, req);
}

HttpResult ServerProcess::Request(const std::string& method, const std::string& target,
                                  const std::string& token, const std::string& body,
                                  const std::string& content_type) const {
  return HttpRequest(port_, method, target, token, body, content_type);
}

HttpResult ServerProcess::Upload(const std::string& target, const std::string& token,
                                 const std::string& file) const {
  http::request<http::file_body> req{http::verb::put, target, 11};
  req.set(http::field::authorization, "Bearer " + token);
  beast::error_code ec;
  req.body().open(file.c_str(), beast::file_mode::scan, ec);
  if (ec) throw std::runtime_error("cannot open " + file);
  return Send(port_, req);
}

int64_t PeakRssKb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::atoll(line.c_str() + 6);
  }
  return -1;
}

std::string AddUser(const std::string& data_dir, const std::string& name, bool admin) {
  const CommandResult r =
      RunHandkin("user add " + name + " --data " + data_dir + (admin ? " --admin" : ""));
  if (r.exit_code != 0) throw std::runtime_error("user add failed: " + r.err);
  std::string token = r.out;
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r')) token.pop_back();
  return token;
}

nlohmann::json WaitForJob(const ServerProcess& server, const std::string& token,
                          const std::string& job, double seconds) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  nlohmann::json j;
  while (std::chrono::steady_clock::now() < until) {
    j = server.Request("GET", "/v1/jobs/" + job, token).Json();
    const std::string state = j.value("state", "");
    if (state == "succeeded" || state == "failed" || state == "cancelled") return j;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ADD_FAILURE() << "job " << job << " still " << j.dump();
  return j;
}

}  // namespace handkin::testing
