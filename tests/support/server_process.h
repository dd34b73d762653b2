// End-to-end test helpers: the real `handkin serve` on a free loopback port with its own data
// directory, and a small HTTP/1.1 client (Boost.Beast, synchronous) to talk to it.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

namespace handkin::testing {

struct HttpResult {
  int status = 0;
  std::map<std::string, std::string> headers;  // names in lower case
  std::string body;
  nlohmann::json Json() const;  // the body parsed (discarded value when not JSON)
};

// One request to any HTTP server on loopback (the service, a browser's DevTools endpoint).
HttpResult HttpRequest(int port, const std::string& method, const std::string& target,
                       const std::string& token = "", const std::string& body = "",
                       const std::string& content_type = "application/json");

class ServerProcess {
 public:
  // Starts `handkin serve --listen 127.0.0.1:0 --data DATA_DIR [extra]` and waits until it
  // listens. Fails the test (and throws) when it does not.
  explicit ServerProcess(std::string data_dir, std::string extra_args = "");
  ~ServerProcess();  // SIGTERM, then wait

  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  void Kill();      // SIGKILL and wait: a crash
  int Terminate();  // SIGTERM and wait; the exit status

  HttpResult Request(const std::string& method, const std::string& target,
                     const std::string& token = "", const std::string& body = "",
                     const std::string& content_type = "application/json") const;
  // PUT with the file's bytes as the body.
  HttpResult Upload(const std::string& target, const std::string& token,
                    const std::string& file) const;

 private:
  std::string data_dir_;
  pid_t pid_ = -1;
  int port_ = 0;
};

// Peak resident memory of a process (kB, VmHWM from /proc); -1 when unknown.
int64_t PeakRssKb(pid_t pid);

// `handkin user add NAME --data DIR`: the token.
std::string AddUser(const std::string& data_dir, const std::string& name, bool admin = false);

// Polls GET /v1/jobs/{job} until the job ends (succeeded, failed, cancelled); its last state.
// Fails the test (without throwing) when it has not ended within `seconds`.
nlohmann::json WaitForJob(const ServerProcess& server, const std::string& token,
                          const std::string& job, double seconds = 300);

}  // namespace handkin::testing
