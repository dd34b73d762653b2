// The service's SQLite database: one file on local disk, WAL journal, a busy timeout so that
// concurrent writers queue instead of failing, foreign keys on, and the schema of
// migrations/ applied at open.
//
//   StatusOr<std::unique_ptr<Database>> db = Database::Open(dir + "/handkin.db");
//   {
//     WriteTransaction tx(**db);                  // BEGIN IMMEDIATE: the one writer
//     Statement s = (*db)->Prepare("INSERT INTO files VALUES (?, ?, ?)");
//     s.Bind(1, sha).Bind(2, size).Bind(3, now);
//     HANDKIN_RETURN_IF_ERROR(s.Run());
//     HANDKIN_RETURN_IF_ERROR(tx.Commit());      // rolled back if not committed
//   }
//
// A Database is one connection; use it from one thread at a time (each worker and each HTTP
// handler thread opens its own). Errors come back as Status with reason "database-error" (or
// "database-busy" when the busy timeout ran out).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/util/status.h"

struct sqlite3;
struct sqlite3_stmt;

namespace handkin {

class Database;

// A prepared statement. Bind parameters (1-based), then Run() for statements without rows, or
// Step() until it returns false, reading columns (0-based) in between.
class Statement {
 public:
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;
  ~Statement();

  Statement& Bind(int index, std::string_view text);
  Statement& Bind(int index, const char* text) { return Bind(index, std::string_view(text)); }
  Statement& Bind(int index, const std::string& text) {
    return Bind(index, std::string_view(text));
  }
  Statement& Bind(int index, int64_t value);
  Statement& Bind(int index, int value) { return Bind(index, int64_t{value}); }
  Statement& Bind(int index, double value);
  Statement& BindNull(int index);
  Statement& Bind(int index, const std::optional<std::string>& text);

  // One step: true with a row to read, false when done; errors (including a failed Bind) as
  // Status.
  StatusOr<bool> Step();
  // Steps to the end, for statements that return no rows (or whose rows are not needed).
  Status Run();
  // Ends the statement's read. A statement left on a row holds a read transaction (a WAL
  // snapshot) open, and a later write on the connection then fails at once with "database is
  // locked" instead of waiting: reset (or destroy) single-row reads before writing.
  void Reset();

  std::string Text(int column) const;
  std::optional<std::string> OptionalText(int column) const;
  int64_t Int(int column) const;
  double Real(int column) const;
  bool IsNull(int column) const;

 private:
  friend class Database;
  Statement(sqlite3* db, sqlite3_stmt* stmt, Status prepare_status);
  sqlite3* db_;
  sqlite3_stmt* stmt_;
  Status status_;  // the first error of Prepare or Bind
};

class Database {
 public:
  struct Options {
    int busy_timeout_ms = 10000;
    bool apply_migrations = true;
  };

  static StatusOr<std::unique_ptr<Database>> Open(const std::string& path, const Options& options);
  static StatusOr<std::unique_ptr<Database>> Open(const std::string& path) {
    return Open(path, Options{});
  }
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  Statement Prepare(std::string_view sql);
  // Runs one or more statements without parameters.
  Status Exec(std::string_view sql);
  // PRAGMA user_version: the number of the last migration applied.
  StatusOr<int> SchemaVersion();
  // PRAGMA integrity_check: "ok" or what is wrong.
  StatusOr<std::string> IntegrityCheck();
  int64_t Changes() const;  // rows changed by the last statement
  const std::string& path() const { return path_; }

 private:
  Database(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  Status ApplyMigrations();
  sqlite3* db_;
  std::string path_;
};

// BEGIN IMMEDIATE on construction (the write lock, waiting up to the busy timeout); ROLLBACK
// on destruction unless Commit() succeeded.
class WriteTransaction {
 public:
  explicit WriteTransaction(Database& db);
  ~WriteTransaction();
  WriteTransaction(const WriteTransaction&) = delete;
  WriteTransaction& operator=(const WriteTransaction&) = delete;

  // Whether BEGIN IMMEDIATE succeeded; check before writing.
  const Status& status() const { return begin_; }
  Status Commit();

 private:
  Database& db_;
  Status begin_;
  bool done_ = false;
};

// The migrations compiled into the binary, in order: {number, sql}.
struct Migration {
  int number;
  std::string_view name;
  std::string_view sql;
};
const std::vector<Migration>& Migrations();

}  // namespace handkin
