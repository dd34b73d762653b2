#include "server/store/database.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sqlite3.h>

namespace handkin {
namespace {

// A busy database or a broken constraint reaches clients (503, 409): their message is
// SQLite's explanation alone, and the statement goes to the log. Other failures are
// withheld from clients anyway (500, api/problem.h) and keep the statement.
Status SqliteError(sqlite3* db, int rc, std::string_view what) {
  const char* detail = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) {
    spdlog::warn("database busy: {}: {}", what, detail);
    return UnavailableError("database-busy", fmt::format("the database is busy ({})", detail));
  }
  if (rc == SQLITE_CONSTRAINT || (rc & 0xff) == SQLITE_CONSTRAINT) {
    spdlog::warn("constraint: {}: {}", what, detail);
    return Status(StatusCode::kAlreadyExists, "database-constraint",
                  fmt::format("the change conflicts with what is stored ({})", detail));
  }
  return Status(StatusCode::kInternal, "database-error", fmt::format("{}: {}", what, detail));
}

}  // namespace

// --- Statement ---------------------------------------------------------------------------

Statement::Statement(sqlite3* db, sqlite3_stmt* stmt, Status prepare_status)
    : db_(db), stmt_(stmt), status_(std::move(prepare_status)) {}

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_), stmt_(other.stmt_), status_(std::move(other.status_)) {
  other.stmt_ = nullptr;
}

Statement::~Statement() {
  sqlite3_finalize(stmt_);
}

Statement& Statement::Bind(int index, std::string_view text) {
  if (status_.ok() && sqlite3_bind_text(stmt_, index, text.data(), static_cast<int>(text.size()),
                                        SQLITE_TRANSIENT) != SQLITE_OK) {
    status_ = SqliteError(db_, sqlite3_errcode(db_), "bind");
  }
  return *this;
}

Statement& Statement::Bind(int index, int64_t value) {
  if (status_.ok() && sqlite3_bind_int64(stmt_, index, value) != SQLITE_OK)
    status_ = SqliteError(db_, sqlite3_errcode(db_), "bind");
  return *this;
}

Statement& Statement::Bind(int index, double value) {
  if (status_.ok() && sqlite3_bind_double(stmt_, index, value) != SQLITE_OK)
    status_ = SqliteError(db_, sqlite3_errcode(db_), "bind");
  return *this;
}

Statement& Statement::BindNull(int index) {
  if (status_.ok() && sqlite3_bind_null(stmt_, index) != SQLITE_OK)
    status_ = SqliteError(db_, sqlite3_errcode(db_), "bind");
  return *this;
}

Statement& Statement::Bind(int index, const std::optional<std::string>& text) {
  return text ? Bind(index, std::string_view(*text)) : BindNull(index);
}

StatusOr<bool> Statement::Step() {
  if (!status_.ok()) return status_;
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return SqliteError(db_, rc, sqlite3_sql(stmt_) ? sqlite3_sql(stmt_) : "step");
}

Status Statement::Run() {
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, Step());
    if (!row) return Status::Ok();
  }
}

void Statement::Reset() {
  sqlite3_reset(stmt_);
}

std::string Statement::Text(int column) const {
  const unsigned char* t = sqlite3_column_text(stmt_, column);
  return t ? std::string(reinterpret_cast<const char*>(t),
                         static_cast<size_t>(sqlite3_column_bytes(stmt_, column)))
           : std::string();
}

std::optional<std::string> Statement::OptionalText(int column) const {
  if (IsNull(column)) return std::nullopt;
  return Text(column);
}

int64_t Statement::Int(int column) const {
  return sqlite3_column_int64(stmt_, column);
}
double Statement::Real(int column) const {
  return sqlite3_column_double(stmt_, column);
}
bool Statement::IsNull(int column) const {
  return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
}

// --- Database ----------------------------------------------------------------------------

StatusOr<std::unique_ptr<Database>> Database::Open(const std::string& path,
                                                   const Options& options) {
  sqlite3* raw = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &raw,
                      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    Status s = UnavailableError("database-unavailable",
                                fmt::format("cannot open {}: {}", path, sqlite3_errstr(rc)));
    sqlite3_close(raw);
    return s;
  }
  std::unique_ptr<Database> db(new Database(raw, path));
  sqlite3_busy_timeout(raw, options.busy_timeout_ms);
  // WAL: readers never block the writer nor it them. synchronous=FULL: a commit is on disk
  // when it returns, so what was acknowledged survives a crash of the machine, not only of
  // the process.
  HANDKIN_RETURN_IF_ERROR(
      db->Exec("PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL; PRAGMA foreign_keys=ON;"));
  if (options.apply_migrations) HANDKIN_RETURN_IF_ERROR(db->ApplyMigrations());
  return db;
}

Database::~Database() {
  sqlite3_close(db_);
}

Statement Database::Prepare(std::string_view sql) {
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
  return Statement(db_, stmt, rc == SQLITE_OK ? Status::Ok() : SqliteError(db_, rc, "prepare"));
}

Status Database::Exec(std::string_view sql) {
  const std::string text(sql);
  char* error = nullptr;
  const int rc = sqlite3_exec(db_, text.c_str(), nullptr, nullptr, &error);
  if (rc == SQLITE_OK) return Status::Ok();
  Status s = SqliteError(db_, rc, error ? error : "exec");
  sqlite3_free(error);
  return s;
}

StatusOr<int> Database::SchemaVersion() {
  Statement s = Prepare("PRAGMA user_version");
  HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
  return row ? static_cast<int>(s.Int(0)) : 0;
}

StatusOr<std::string> Database::IntegrityCheck() {
  Statement s = Prepare("PRAGMA integrity_check");
  std::string out;
  while (true) {
    HANDKIN_ASSIGN_OR_RETURN(const bool row, s.Step());
    if (!row) break;
    out += (out.empty() ? "" : "; ") + s.Text(0);
  }
  return out;
}

int64_t Database::Changes() const {
  return sqlite3_changes64(db_);
}

Status Database::ApplyMigrations() {
  for (const Migration& m : Migrations()) {
    // Each migration and its version bump in one write transaction: two servers starting at
    // once apply it once (the second sees the new version after taking the lock).
    WriteTransaction tx(*this);
    HANDKIN_RETURN_IF_ERROR(tx.status());
    HANDKIN_ASSIGN_OR_RETURN(const int version, SchemaVersion());
    if (m.number <= version) continue;
    if (m.number != version + 1) {
      return DataLossError("database-schema",
                           fmt::format("{} is at schema version {}, but the next migration is "
                                       "{} ({}); the migrations are not contiguous",
                                       path_, version, m.number, m.name));
    }
    HANDKIN_RETURN_IF_ERROR(Exec(m.sql).WithContext(fmt::format("migration {}", m.name)));
    HANDKIN_RETURN_IF_ERROR(Exec(fmt::format("PRAGMA user_version = {}", m.number)));
    HANDKIN_RETURN_IF_ERROR(tx.Commit());
  }
  HANDKIN_ASSIGN_OR_RETURN(const int version, SchemaVersion());
  if (!Migrations().empty() && version > Migrations().back().number) {
    return FailedPreconditionError(
        "database-schema",
        fmt::format("{} is at schema version {}, newer than this handkin knows ({}): upgrade "
                    "handkin",
                    path_, version, Migrations().back().number));
  }
  return Status::Ok();
}

// --- WriteTransaction --------------------------------------------------------------------

WriteTransaction::WriteTransaction(Database& db) : db_(db), begin_(db.Exec("BEGIN IMMEDIATE")) {}

WriteTransaction::~WriteTransaction() {
  if (begin_.ok() && !done_) (void)db_.Exec("ROLLBACK");
}

Status WriteTransaction::Commit() {
  HANDKIN_RETURN_IF_ERROR(begin_);
  Status s = db_.Exec("COMMIT");
  if (s.ok()) done_ = true;
  return s;
}

}  // namespace handkin
