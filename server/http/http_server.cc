#include "server/http/http_server.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <filesystem>
#include <fstream>
#include <optional>
#include <thread>
#include <vector>

#include "server/http/hashing_file_body.h"
#include "server/store/job_store.h"
#include "server/store/sha256.h"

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

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(tcp::socket socket, const api::Router& router, const HttpServerOptions& options)
      : stream_(std::move(socket)), router_(router), options_(options) {}

  void Start() {
    asio::dispatch(stream_.get_executor(),
                   beast::bind_front_handler(&Session::ReadHeader, shared_from_this()));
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

  void OnHeader(beast::error_code ec, size_t) {
    if (ec == http::error::end_of_stream || ec == beast::error::timeout ||
        ec == asio::error::operation_aborted || ec == asio::error::connection_reset) {
      return Close();
    }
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
    const bool expects_continue = beast::iequals(h[http::field::expect], "100-continue");

    if (router_.IsUpload(request_.method, request_.path)) {
      upload_path_ = options_.upload_dir + "/" + NewId();
      upload_.emplace(std::move(*header_));
      upload_->body_limit(options_.upload_limit);
      upload_->get().body().open(upload_path_.c_str(), ec);
      if (ec) {
        return Reply(ProblemResponse(503, "upload-write-failed", ec.message()), false);
      }
      if (expects_continue) return Continue(&Session::ReadUpload);
      return ReadUpload();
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

  void ReadUpload() {
    // Large reads: the buffer's free capacity decides how much each read takes (with the few
    // KiB left after the header, an upload crawled at 90 MB/s; with 1 MiB it runs at 500).
    buffer_.reserve(1 << 20);
    stream_.expires_after(options_.upload_timeout);
    http::async_read(stream_, buffer_, *upload_,
                     beast::bind_front_handler(&Session::OnUploadBody, shared_from_this()));
  }

  void OnSmallBody(beast::error_code ec, size_t) {
    if (ec == http::error::body_limit) {
      return Reply(ProblemResponse(413, "body-too-large", "the request body is too large"), false);
    }
    if (ec) return Close();
    request_.body = std::move(small_->get().body());
    small_.reset();
    Handle();
  }

  void OnUploadBody(beast::error_code ec, size_t) {
    beast::error_code close_ec;
    upload_->get().body().file.close(close_ec);
    if (ec) {
      std::error_code rm;
      std::filesystem::remove(upload_path_, rm);
      if (ec == http::error::body_limit) {
        return Reply(
            ProblemResponse(413, "upload-too-large",
                            fmt::format("uploads are limited to {} bytes", options_.upload_limit)),
            false);
      }
      return Close();
    }
    request_.body_file = upload_path_;
    request_.body_size = static_cast<int64_t>(upload_->get().body().size);
    request_.body_sha256 = upload_->get().body().sha->HexDigest();
    upload_.reset();
    Handle();
    // The handler took the file or removed it; never leave it behind.
    std::error_code rm;
    std::filesystem::remove(upload_path_, rm);
  }

  void Handle() {
    api::Response response;
    try {
      response = router_.Route(request_);
    } catch (const std::exception& e) {
      spdlog::error("{} {}: {}", request_.method, request_.path, e.what());
      response = api::Response::Problem(InternalError(e.what()), request_.path);
    }
    Reply(std::move(response), keep_alive_);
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
      return Reply(ProblemResponse(500, "download-unreadable", ec.message()), keep_alive);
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
  beast::flat_buffer buffer_;
  const api::Router& router_;
  const HttpServerOptions& options_;
  std::optional<http::request_parser<http::empty_body>> header_;
  std::optional<http::request_parser<http::string_body>> small_;
  std::optional<http::request_parser<HashingFileBody>> upload_;
  std::string upload_path_;
  api::Request request_;
  bool keep_alive_ = true;
};

}  // namespace

struct HttpServer::Impl {
  Impl(const api::Router& r, HttpServerOptions o)
      : router(r), options(std::move(o)), ioc(std::max(1, options.io_threads)), acceptor(ioc) {}

  void Accept() {
    acceptor.async_accept(asio::make_strand(ioc), [this](beast::error_code ec, tcp::socket s) {
      if (ec) {
        if (ec != asio::error::operation_aborted) Accept();
        return;
      }
      std::make_shared<Session>(std::move(s), router, options)->Start();
      Accept();
    });
  }

  const api::Router& router;
  HttpServerOptions options;
  asio::io_context ioc;
  tcp::acceptor acceptor;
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
    impl_->threads.emplace_back([this] { impl_->ioc.run(); });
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
  impl_->ioc.stop();
  for (std::thread& t : impl_->threads) {
    if (t.joinable()) t.join();
  }
  impl_->threads.clear();
}

}  // namespace handkin
