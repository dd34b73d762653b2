#include "server/http/http_server.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "core/util/ids.h"
#include "server/http/hashing_file_body.h"

namespace handkin {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;

api::Response ProblemResponse(int http_status, const char* reason, std::string message) {
  return api::Response::Problem(
      http_status, Status(StatusCode::kInvalidArgument, reason, std::move(message)), "");
}

// Runs `ioc` until it is stopped; an exception that escapes a handler is logged and the loop
// goes on, so that no request can end an I/O thread.
void RunLoop(asio::io_context& ioc) {
  while (true) {
    try {
      ioc.run();
      return;
    } catch (const std::exception& e) {
      spdlog::error("http: uncaught in an I/O thread: {}", e.what());
    } catch (...) {
      spdlog::error("http: uncaught non-standard exception in an I/O thread");
    }
  }
}

// What the sessions share: the router, the options, the handler threads and the count of
// open connections.
struct Shared {
  const api::Router& router;
  const HttpServerOptions& options;
  asio::io_context& handlers;
  std::atomic<int> connections{0};
  std::mutex clients_mutex;
  std::map<std::string, int> per_client;  // open connections by remote address

  // Counts a connection in; false when it is over a cap (it is counted all the same, and
  // counted out when its session ends).
  bool Admit(const std::string& client) {
    const int total = ++connections;
    std::lock_guard lock(clients_mutex);
    const int mine = ++per_client[client];
    return total <= options.max_connections && mine <= options.max_connections_per_client;
  }
  void Leave(const std::string& client) {
    --connections;
    std::lock_guard lock(clients_mutex);
    if (--per_client[client] <= 0) per_client.erase(client);
  }
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, Shared& shared)
      : stream_(std::move(socket)), shared_(shared), options_(shared.options) {
    beast::error_code ec;
    client_ = stream_.socket().remote_endpoint(ec).address().to_string();
    admitted_ = shared_.Admit(client_);
  }
  ~Session() {
    RemoveUploadFile();  // a peer gone mid-upload, a server stopping: never left in tmp/
    shared_.Leave(client_);
  }
  bool admitted() const { return admitted_; }

  void Start() {
    asio::dispatch(stream_.get_executor(),
                   beast::bind_front_handler(&Session::ReadHeader, shared_from_this()));
  }

  // A connection over the cap: told so, then closed.
  void Refuse() {
    asio::dispatch(stream_.get_executor(), [self = shared_from_this()] {
      api::Response r = ProblemResponse(
          503, "server-busy",
          fmt::format("too many connections are open (at most {}, {} from one address); retry",
                      self->options_.max_connections, self->options_.max_connections_per_client));
      r.headers.emplace_back("Retry-After", "1");
      self->Reply(std::move(r), false);
    });
  }

 private:
  void ReadHeader() {
    header_.emplace();
    header_->header_limit(static_cast<std::uint32_t>(options_.header_limit));
    header_->body_limit(options_.upload_limit);
    stream_.expires_after(options_.read_timeout);
    http::async_read_header(stream_, buffer_, *header_,
                            beast::bind_front_handler(&Session::OnHeader, shared_from_this()));
  }

  static bool IsNetworkEnd(beast::error_code ec) {
    return ec == http::error::end_of_stream || ec == beast::error::timeout ||
           ec == asio::error::operation_aborted || ec == asio::error::connection_reset ||
           ec == asio::error::eof || ec == asio::error::broken_pipe;
  }

  void OnHeader(beast::error_code ec, size_t) {
    if (IsNetworkEnd(ec)) return Close();
    if (ec == http::error::body_limit) {  // a Content-Length over every limit
      return Reply(ProblemResponse(413, "body-too-large",
                                   fmt::format("request bodies are limited to {} bytes",
                                               options_.upload_limit)),
                   false);
    }
    if (ec == http::error::header_limit) {
      return Reply(ProblemResponse(431, "headers-too-large", "the request headers are too large"),
                   false);
    }
    if (ec) return Reply(ProblemResponse(400, "http-malformed", ec.message()), false);

    const auto& h = header_->get();
    request_ = {};
    request_.method = std::string(h.method_string());
    const std::string target(h.target());
    const size_t q = target.find('?');
    request_.path = target.substr(0, q);
    if (q != std::string::npos) request_.query = api::ParseQuery(target.substr(q + 1));
    for (const auto& field : h) {
      std::string name(field.name_string());
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      request_.headers[name] = std::string(field.value());
    }
    keep_alive_ = h.keep_alive();
    const bool has_body = header_->chunked() || header_->content_length().value_or(0) > 0;

    // The route and the credentials decide before any body is read.
    api::RouteCheck check = shared_.router.Check(request_);
    if (check.refusal) return Reply(std::move(*check.refusal), keep_alive_ && !has_body);
    request_.principal = std::move(check.principal);
    offload_ = check.options.offload;
    const bool expects_continue = beast::iequals(h[http::field::expect], "100-continue");

    if (check.options.upload) {
      upload_path_ = options_.upload_dir + "/" + NewId();
      upload_.emplace(std::move(*header_));
      upload_->body_limit(options_.upload_limit);
      upload_->get().body().open(upload_path_.c_str(), ec);
      if (ec) {
        upload_path_.clear();
        return Reply(ProblemResponse(503, "upload-write-failed", "cannot receive the upload"),
                     false);
      }
      if (expects_continue) return Continue(&Session::StartUpload);
      return StartUpload();
    }
    if (h.has_content_length() && header_->content_length() &&
        *header_->content_length() > options_.body_limit) {
      return Reply(ProblemResponse(
                       413, "body-too-large",
                       fmt::format("request bodies are limited to {} bytes", options_.body_limit)),
                   false);
    }
    small_.emplace(std::move(*header_));
    small_->body_limit(options_.body_limit);
    if (expects_continue) return Continue(&Session::ReadSmall);
    ReadSmall();
  }

  // "100 Continue" for clients (curl) that wait for it before sending a body.
  void Continue(void (Session::*next)()) {
    auto res = std::make_shared<http::response<http::empty_body>>(http::status::continue_, 11);
    http::async_write(stream_, *res,
                      [self = shared_from_this(), res, next](beast::error_code ec, size_t) {
                        if (ec) return self->Close();
                        ((*self).*next)();
                      });
  }

  void ReadSmall() {
    stream_.expires_after(options_.read_timeout);
    http::async_read(stream_, buffer_, *small_,
                     beast::bind_front_handler(&Session::OnSmallBody, shared_from_this()));
  }

  // A malformed body (bad chunk sizes, ...) is answered; a vanished peer is not.
  void OnBodyError(beast::error_code ec, bool upload) {
    if (IsNetworkEnd(ec)) return Close();
    if (ec == http::error::body_limit) {
      return Reply(
          ProblemResponse(
              413, upload ? "upload-too-large" : "body-too-large",
              fmt::format("{} are limited to {} bytes", upload ? "uploads" : "request bodies",
                          upload ? options_.upload_limit : options_.body_limit)),
          false);
    }
    Reply(ProblemResponse(400, "http-malformed", ec.message()), false);
  }

  void OnSmallBody(beast::error_code ec, size_t) {
    if (ec) return OnBodyError(ec, /*upload=*/false);
    request_.body = std::move(small_->get().body());
    small_.reset();
    Handle();
  }

  void StartUpload() {
    // Large reads: the buffer's free capacity decides how much each read takes (with the few
    // KiB left after the header, an upload crawled at 90 MB/s; with 1 MiB it runs at 500).
    buffer_.reserve(1 << 20);
    upload_started_ = window_started_ = std::chrono::steady_clock::now();
    window_bytes_ = 0;
    ReadUploadSome();
  }

  // The body in pieces, so that its rate can be watched: each window must bring at least
  // min_upload_bytes_per_second * window bytes, and no read may wait longer than a window.
  void ReadUploadSome() {
    if (upload_->is_done()) return OnUploadDone();
    stream_.expires_after(options_.upload_rate_window);
    http::async_read_some(stream_, buffer_, *upload_,
                          beast::bind_front_handler(&Session::OnUploadSome, shared_from_this()));
  }

  void OnUploadSome(beast::error_code ec, size_t bytes) {
    const auto now = std::chrono::steady_clock::now();
    if (ec == beast::error::timeout) {  // the stream closed the socket: nobody to tell
      DiscardUpload();
      return Close();
    }
    if (ec) {
      DiscardUpload();
      return OnBodyError(ec, /*upload=*/true);
    }
    window_bytes_ += bytes;
    if (now - window_started_ >= options_.upload_rate_window) {
      const double seconds = std::chrono::duration<double>(now - window_started_).count();
      if (static_cast<double>(window_bytes_) <
          static_cast<double>(options_.min_upload_bytes_per_second) * seconds) {
        return UploadTooSlow();
      }
      window_started_ = now;
      window_bytes_ = 0;
    }
    if (now - upload_started_ > options_.upload_timeout) {
      DiscardUpload();
      return Reply(ProblemResponse(408, "upload-timeout", "the upload took too long"), false);
    }
    ReadUploadSome();
  }

  void UploadTooSlow() {
    DiscardUpload();
    Reply(ProblemResponse(408, "upload-too-slow",
                          fmt::format("the upload arrived slower than {} KiB/s over {} s",
                                      options_.min_upload_bytes_per_second / 1024,
                                      options_.upload_rate_window.count())),
          false);
  }

  void DiscardUpload() {
    beast::error_code close_ec;
    if (upload_) upload_->get().body().file.close(close_ec);
    upload_.reset();
    RemoveUploadFile();
  }

  void RemoveUploadFile() {
    if (upload_path_.empty()) return;
    std::error_code rm;
    std::filesystem::remove(upload_path_, rm);
    upload_path_.clear();
  }

  void OnUploadDone() {
    beast::error_code close_ec;
    upload_->get().body().file.close(close_ec);
    request_.body_file = upload_path_;
    request_.body_size = static_cast<int64_t>(upload_->get().body().size);
    request_.body_sha256 = upload_->get().body().sha->HexDigest();
    upload_.reset();
    Handle();
  }

  api::Response RouteSafely() {
    try {
      return shared_.router.Route(request_);
    } catch (const std::bad_alloc&) {
      return api::Response::Problem(Status(StatusCode::kResourceExhausted, "server-out-of-memory",
                                           "the server had not the memory for this request"),
                                    request_.path);
    } catch (const std::exception& e) {
      return api::Response::Problem(InternalError(e.what()), request_.path);
    } catch (...) {
      return api::Response::Problem(InternalError("non-standard exception"), request_.path);
    }
  }

  // Fast handlers run here; slow ones on the handler threads, their reply posted back. The
  // upload's file is the handler's to take or leave: whatever is left is removed after it.
  void Handle() {
    if (!offload_) {
      api::Response response = RouteSafely();
      RemoveUploadFile();
      return Reply(std::move(response), keep_alive_);
    }
    asio::post(shared_.handlers, [self = shared_from_this()] {
      auto response = std::make_shared<api::Response>(self->RouteSafely());
      self->RemoveUploadFile();
      asio::post(self->stream_.get_executor(),
                 [self, response] { self->Reply(std::move(*response), self->keep_alive_); });
    });
  }

  void Reply(api::Response r, bool keep_alive) {
    if (!r.body_file.empty()) return ReplyWithFile(std::move(r), keep_alive);
    auto res = std::make_shared<http::response<http::string_body>>(
        static_cast<http::status>(r.status), 11);
    res->body() = std::move(r.body);
    Send(std::move(res), r, keep_alive);
  }

  // Downloads: the file streamed from disk by Beast's file_body, never read whole.
  void ReplyWithFile(api::Response r, bool keep_alive) {
    http::file_body::value_type file;
    beast::error_code ec;
    file.open(r.body_file.c_str(), beast::file_mode::scan, ec);
    if (ec) {
      spdlog::error("http: cannot send {}: {}", r.body_file, ec.message());
      return Reply(ProblemResponse(500, "download-unreadable", "the file cannot be read"),
                   keep_alive);
    }
    auto res = std::make_shared<http::response<http::file_body>>(
        std::piecewise_construct, std::make_tuple(std::move(file)),
        std::make_tuple(static_cast<http::status>(r.status), 11));
    Send(std::move(res), r, keep_alive);
  }

  // Headers from `r`, then the write; the next request is read when it is done.
  template <class Body>
  void Send(std::shared_ptr<http::response<Body>> res, const api::Response& r, bool keep_alive) {
    res->set(http::field::server, "handkin");
    if (r.status != 204) res->set(http::field::content_type, r.content_type);
    for (const auto& [name, value] : r.headers) res->set(name, value);
    res->keep_alive(keep_alive);
    res->prepare_payload();
    stream_.expires_after(options_.read_timeout);
    http::async_write(stream_, *res,
                      [self = shared_from_this(), res, keep_alive](beast::error_code ec, size_t) {
                        if (ec || !keep_alive) return self->Close();
                        self->ReadHeader();
                      });
  }

  void Close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  beast::tcp_stream stream_;
  Shared& shared_;
  const HttpServerOptions& options_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::empty_body>> header_;
  std::optional<http::request_parser<http::string_body>> small_;
  std::optional<http::request_parser<HashingFileBody>> upload_;
  std::string upload_path_;
  api::Request request_;
  bool keep_alive_ = true;
  bool offload_ = false;
  std::chrono::steady_clock::time_point upload_started_, window_started_;
  uint64_t window_bytes_ = 0;
  std::string client_;
  bool admitted_ = false;
};

}  // namespace

struct HttpServer::Impl {
  Impl(const api::Router& r, HttpServerOptions o)
      : options(std::move(o)),
        shared{r, options, handlers},
        ioc(std::max(1, options.io_threads)),
        handlers(std::max(1, options.handler_threads)),
        acceptor(ioc),
        backoff(ioc) {}

  void Accept() {
    acceptor.async_accept(asio::make_strand(ioc), [this](beast::error_code ec, tcp::socket s) {
      if (ec == asio::error::operation_aborted) return;
      if (ec == asio::error::no_descriptors || ec.value() == ENFILE || ec.value() == ENOMEM ||
          ec.value() == ENOBUFS) {
        // Out of file descriptors: accepting again at once would spin. Wait, then retry.
        const auto now = std::chrono::steady_clock::now();
        if (now - last_backoff_log > std::chrono::seconds(1)) {  // once a second, not 10 times
          spdlog::warn("http: accept: {}; retrying every 100 ms", ec.message());
          last_backoff_log = now;
        }
        backoff.expires_after(std::chrono::milliseconds(100));
        backoff.async_wait([this](beast::error_code wait_ec) {
          if (!wait_ec) Accept();
        });
        return;
      }
      if (!ec) {
        auto session = std::make_shared<Session>(std::move(s), shared);
        if (session->admitted()) {
          session->Start();
        } else {
          session->Refuse();
        }
      }
      Accept();
    });
  }

  HttpServerOptions options;
  // Before the io_contexts: destroying them destroys the sessions their pending handlers
  // hold, and a session counts itself out of `shared` as it goes.
  Shared shared;
  asio::io_context ioc;
  asio::io_context handlers;
  std::optional<asio::executor_work_guard<asio::io_context::executor_type>> handlers_work;
  tcp::acceptor acceptor;
  asio::steady_timer backoff;
  std::chrono::steady_clock::time_point last_backoff_log{};
  std::vector<std::thread> threads;
};

HttpServer::HttpServer(const api::Router& router, HttpServerOptions options)
    : impl_(std::make_unique<Impl>(router, std::move(options))) {}

HttpServer::~HttpServer() {
  Stop();
}

Status HttpServer::Start() {
  beast::error_code ec;
  const auto address = asio::ip::make_address(impl_->options.address, ec);
  if (ec) {
    return InvalidArgumentError("listen-invalid",
                                fmt::format("bad address '{}'", impl_->options.address));
  }
  const tcp::endpoint endpoint(address, impl_->options.port);
  auto& a = impl_->acceptor;
  a.open(endpoint.protocol(), ec);
  if (!ec) a.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) a.bind(endpoint, ec);
  if (!ec) a.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) {
    return UnavailableError("listen-failed",
                            fmt::format("cannot listen on {}:{}: {}", impl_->options.address,
                                        impl_->options.port, ec.message()));
  }
  impl_->Accept();
  for (int i = 0; i < std::max(1, impl_->options.io_threads); ++i)
    impl_->threads.emplace_back([this] { RunLoop(impl_->ioc); });
  impl_->handlers_work.emplace(impl_->handlers.get_executor());
  for (int i = 0; i < std::max(1, impl_->options.handler_threads); ++i) {
    impl_->threads.emplace_back([this] {
      // Below the I/O threads: a validation must not delay a health check.
      ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), 10);
      RunLoop(impl_->handlers);
    });
  }
  return Status::Ok();
}

uint16_t HttpServer::port() const {
  beast::error_code ec;
  return impl_->acceptor.local_endpoint(ec).port();
}

void HttpServer::Stop() {
  if (!impl_) return;
  beast::error_code ec;
  impl_->acceptor.close(ec);
  impl_->handlers_work.reset();
  impl_->ioc.stop();
  impl_->handlers.stop();
  for (std::thread& t : impl_->threads) {
    if (t.joinable()) t.join();
  }
  impl_->threads.clear();
}

}  // namespace handkin
