// The HTTP listener: Boost.Beast, asynchronous, keep-alive, with limits on header and body
// sizes and timeouts on every read. Requests go to an api::Router; uploads (routes the router
// marks so) are streamed straight to a temporary file and hashed, never held in memory.
//
// Nothing of a body is read before the router has seen the headers (Router::Check): an
// unknown route or a request without valid credentials is answered at once (404/405/401, no
// "100 Continue") and the connection closed. Connections are capped, uploads must keep a
// minimum rate, and slow handlers run on their own threads.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "api/router.h"
#include "core/util/status.h"

namespace handkin {

struct HttpServerOptions {
  std::string address = "127.0.0.1";
  uint16_t port = 8080;  // 0: any free port (see HttpServer::port())
  int io_threads = 2;
  // Threads for the handlers of slow routes (RouteOptions::offload: validating uploads,
  // building bundles), run at a lower priority than the I/O threads so that health checks
  // and status polls are answered while they work.
  int handler_threads = 4;
  size_t header_limit = 16 * 1024;
  uint64_t body_limit = 1 << 20;              // JSON bodies
  uint64_t upload_limit = uint64_t{4} << 30;  // uploaded volumes
  std::chrono::seconds read_timeout{30};      // headers and small bodies; idle keep-alive
  std::chrono::seconds upload_timeout{3600};  // a whole upload body
  // An upload slower than this on average over a window is cut (408 "upload-too-slow"):
  // a client that trickles bytes cannot hold a connection and a file open for an hour.
  uint64_t min_upload_bytes_per_second = 64 * 1024;
  std::chrono::seconds upload_rate_window{30};
  // Connections at once; beyond it a new connection is answered 503 "server-busy" and closed.
  int max_connections = 512;
  // Connections at once from one address, so that one client cannot hold all of them.
  int max_connections_per_client = 128;
  std::string upload_dir;  // where uploads are received
};

class HttpServer {
 public:
  HttpServer(const api::Router& router, HttpServerOptions options);
  ~HttpServer();  // Stop()

  // Binds, listens and starts the I/O threads.
  Status Start();
  uint16_t port() const;
  // Stops accepting, closes every connection and joins the I/O threads.
  void Stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace handkin
