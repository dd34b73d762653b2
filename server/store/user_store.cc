#include "server/store/user_store.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>

#include "core/util/clock.h"
#include "server/store/job_store.h"
#include "server/store/sha256.h"

namespace handkin {

StatusOr<NewUser> UserStore::Create(const std::string& name, bool is_admin) {
  const bool valid = !name.empty() && name.size() <= 64 &&
                     std::all_of(name.begin(), name.end(), [](unsigned char c) {
                       return std::isalnum(c) || c == '.' || c == '-' || c == '_' || c == '@';
                     });
  if (!valid) {
    return InvalidArgumentError(
        "user-name-invalid",
        fmt::format("user name '{}': 1-64 letters, digits, '.', '-', '_' or '@'", name));
  }
  NewUser out;
  out.user = {NewId(), name, is_admin};
  out.token = "hk_" + RandomHex(32);
  Statement s = db_.Prepare(
      "INSERT INTO users (id, name, token_hash, is_admin, created_at) VALUES (?, ?, ?, ?, ?)");
  s.Bind(1, out.user.id).Bind(2, name).Bind(3, Sha256::Of(out.token));
  s.Bind(4, is_admin ? 1 : 0).Bind(5, WallClock());
  if (Status st = s.Run(); !st.ok()) {
    if (st.reason() == "database-constraint") {
      return Status(StatusCode::kAlreadyExists, "user-exists",
                    fmt::format("a user '{}' exists already", name));
    }
    return st;
  }
  return out;
}

StatusOr<User> UserStore::Authenticate(const std::string& token) {
  Statement s = db_.Prepare("SELECT id, name, is_admin FROM users WHERE token_hash = ?");
  s.Bind(1, Sha256::Of(token));
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  if (!row) return Status(StatusCode::kUnauthenticated, "token-invalid", "unknown bearer token");
  return User{s.Text(0), s.Text(1), s.Int(2) != 0};
}

}  // namespace handkin
