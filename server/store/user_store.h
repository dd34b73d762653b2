// Users and their bearer tokens. A token is shown once, when the user is created; only its
// SHA-256 is stored, so a copy of the database gives no one a way in.
#pragma once

#include <optional>
#include <string>

#include "core/util/status.h"
#include "server/store/database.h"

namespace handkin {

struct User {
  std::string id;
  std::string name;
  bool is_admin = false;
};

struct NewUser {
  User user;
  std::string token;  // "hk_" + 64 hex digits; give it to the user, it is not kept
};

class UserStore {
 public:
  explicit UserStore(Database& db) : db_(db) {}

  // kAlreadyExists "user-exists" for a taken name; kInvalidArgument "user-name-invalid" for
  // an empty name or one with characters other than letters, digits, '.', '-', '_', '@'.
  StatusOr<NewUser> Create(const std::string& name, bool is_admin);
  // kUnauthenticated "token-invalid" for an unknown token.
  StatusOr<User> Authenticate(const std::string& token);

 private:
  Database& db_;
};

}  // namespace handkin
