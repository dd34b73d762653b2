// A real browser for end-to-end tests of the web form: headless Chromium driven over the
// Chrome DevTools Protocol (a WebSocket; Boost.Beast is the client). Enough of the protocol to
// load a page, run JavaScript in it (awaiting promises) and put files into a file input, as a
// person choosing files would.
#pragma once

#include <sys/types.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace handkin::testing {

class HeadlessBrowser {
 public:
  // Starts chromium with a fresh profile under `profile_dir`; throws when it does not come up.
  explicit HeadlessBrowser(const std::string& profile_dir);
  ~HeadlessBrowser();  // kills the browser
  HeadlessBrowser(const HeadlessBrowser&) = delete;
  HeadlessBrowser& operator=(const HeadlessBrowser&) = delete;

  // Navigates and waits until the document has loaded.
  void Open(const std::string& url);
  // The expression's value (promises awaited); throws with the page's exception text.
  nlohmann::json Evaluate(const std::string& expression);
  // Sets the files of the <input type=file> matching `selector`.
  void SetFiles(const std::string& selector, const std::vector<std::string>& paths);
  // The page's size in CSS pixels (at one device pixel each).
  void SetViewport(int width, int height);
  // What the page shows now, as PNG bytes.
  std::string Screenshot();

 private:
  nlohmann::json Call(const std::string& method, const nlohmann::json& params);

  struct Connection;
  pid_t pid_ = -1;
  std::unique_ptr<Connection> connection_;
  int next_id_ = 1;
};

}  // namespace handkin::testing
