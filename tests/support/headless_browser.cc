#include "tests/support/headless_browser.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/core/detail/base64.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <fstream>
#include <stdexcept>
#include <thread>

#include "tests/support/server_process.h"

namespace handkin::testing {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;

struct HeadlessBrowser::Connection {
  asio::io_context ioc;
  websocket::stream<beast::tcp_stream> ws{ioc};
};

HeadlessBrowser::HeadlessBrowser(const std::string& profile_dir) {
  pid_ = fork();
  if (pid_ == 0) {
    const std::string profile = "--user-data-dir=" + profile_dir;
    const int null_fd = ::open("/dev/null", O_WRONLY);
    dup2(null_fd, 1);
    dup2(null_fd, 2);
    // WebGL in software (SwiftShader), asked for rather than left to a fallback that
    // Chromium has been retiring: the model viewer draws with it.
    execlp("chromium", "chromium", "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
           "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--remote-debugging-port=0",
           profile.c_str(), "about:blank", static_cast<char*>(nullptr));
    _exit(127);
  }
  // Chromium writes the port it took (and the browser's WebSocket path) into the profile.
  int port = 0;
  for (int i = 0; i < 300 && port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::ifstream f(profile_dir + "/DevToolsActivePort");
    f >> port;
  }
  if (port == 0) throw std::runtime_error("chromium did not open its DevTools port");
  nlohmann::json page;
  for (int i = 0; i < 100 && page.is_null(); ++i) {
    for (const auto& t :
         nlohmann::json::parse(HttpRequest(port, "GET", "/json/list").body, nullptr, false))
      if (t.value("type", "") == "page") page = t;
    if (page.is_null()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (page.is_null()) throw std::runtime_error("chromium has no page");
  const std::string url = page["webSocketDebuggerUrl"];  // ws://127.0.0.1:PORT/devtools/page/ID
  const std::string path = url.substr(url.find('/', 5));
  connection_ = std::make_unique<Connection>();
  beast::get_lowest_layer(connection_->ws)
      .connect({asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)});
  connection_->ws.read_message_max(64 << 20);
  connection_->ws.handshake("127.0.0.1:" + std::to_string(port), path);
}

HeadlessBrowser::~HeadlessBrowser() {
  connection_.reset();
  if (pid_ > 0) {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
}

nlohmann::json HeadlessBrowser::Call(const std::string& method, const nlohmann::json& params) {
  const int id = next_id_++;
  connection_->ws.write(
      asio::buffer(nlohmann::json{{"id", id}, {"method", method}, {"params", params}}.dump()));
  while (true) {  // events may come first
    beast::flat_buffer buffer;
    connection_->ws.read(buffer);
    nlohmann::json m =
        nlohmann::json::parse(beast::buffers_to_string(buffer.data()), nullptr, false);
    if (m.value("id", -1) != id) continue;
    if (m.contains("error")) throw std::runtime_error(method + ": " + m["error"].dump());
    return m["result"];
  }
}

void HeadlessBrowser::Open(const std::string& url) {
  Call("Page.navigate", {{"url", url}});
  for (int i = 0; i < 200; ++i) {
    if (Evaluate("document.readyState") == "complete" && Evaluate("location.href") == url) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  throw std::runtime_error("the page did not load: " + url);
}

nlohmann::json HeadlessBrowser::Evaluate(const std::string& expression) {
  const nlohmann::json r =
      Call("Runtime.evaluate",
           {{"expression", expression}, {"awaitPromise", true}, {"returnByValue", true}});
  if (r.contains("exceptionDetails")) {
    const auto& e = r["exceptionDetails"];
    throw std::runtime_error(
        "page exception: " +
        (e.contains("exception") ? e["exception"].value("description", e.dump()) : e.dump()));
  }
  return r["result"].value("value", nlohmann::json());
}

void HeadlessBrowser::SetFiles(const std::string& selector, const std::vector<std::string>& paths) {
  const int root = Call("DOM.getDocument", nlohmann::json::object())["root"]["nodeId"];
  const int node = Call("DOM.querySelector", {{"nodeId", root}, {"selector", selector}})["nodeId"];
  Call("DOM.setFileInputFiles", {{"files", paths}, {"nodeId", node}});
}

void HeadlessBrowser::SetViewport(int width, int height) {
  Call("Emulation.setDeviceMetricsOverride",
       {{"width", width}, {"height", height}, {"deviceScaleFactor", 1}, {"mobile", false}});
}

std::string HeadlessBrowser::Screenshot() {
  const std::string encoded = Call("Page.captureScreenshot", {{"format", "png"}})["data"];
  std::string png(beast::detail::base64::decoded_size(encoded.size()), '\0');
  const auto [written, read] =
      beast::detail::base64::decode(png.data(), encoded.data(), encoded.size());
  png.resize(written);
  return png;
}

}  // namespace handkin::testing
