#pragma once
// A connection to the results database: SQLite (a file) or PostgreSQL (a libpq connection
// string or URI), behind one small interface so that the schema, the migrations and every query
// are written once. SQL is written with `?` placeholders; the PostgreSQL side numbers them.
// Every value goes through a bound parameter, never into the SQL text. Nothing throws.
//
// Worked example:
//
//   auto target = rig::records::parse_target("/var/lib/rig/sessions/results.sqlite");
//   // or parse_target("host=db.lab dbname=rig"), parse_target("postgresql://db.lab/rig")
//   auto db = rig::records::Database::open(*target);
//   if (!db) return db.error();        // "results database host=db.lab dbname=rig: could not
//                                      //  connect ...: is the server up and reachable?"
//   (*db)->execute("INSERT INTO t(a, b) VALUES (?, ?)", {Value(std::int64_t{1}), Value("x")});
//   auto rows = (*db)->query("SELECT a, b FROM t WHERE a = ?", {Value(std::int64_t{1})});
//   (*rows)[0][1];                     // std::optional<std::string>{"x"}
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "rig/base/result.hpp"

namespace rig::records {

/// Where the results are kept.
struct Target {
  enum class Kind { sqlite, postgresql };
  Kind kind = Kind::sqlite;
  std::string where;  ///< the SQLite file, or the libpq connection string / URI

  /// The file, or the connection string without its password ("host=db dbname=rig user=lab",
  /// "postgresql://lab@db/rig"): what status and messages show.
  std::string shown() const;
  /// "sqlite /path/results.sqlite", "postgresql host=db dbname=rig" (for messages).
  std::string describe() const;
};

/// `--db` text: "postgresql://..." / "postgres://..." or a libpq "key=value ..." string is
/// PostgreSQL, anything else a SQLite file. Empty text is an error.
Result<Target> parse_target(const std::string& text);

/// A bound parameter: NULL, an integer, a double or a text.
using Value = std::variant<std::nullptr_t, std::int64_t, double, std::string>;
/// One row of a query, every column as text (NULL as nullopt; doubles round-trip exactly).
using Row = std::vector<std::optional<std::string>>;

class Database {
 public:
  virtual ~Database() = default;
  /// Opens (SQLite: creates) the database. PostgreSQL waits at most 5 s for the server unless
  /// the connection string sets connect_timeout.
  static Result<std::unique_ptr<Database>> open(const Target& target);

  virtual Target::Kind kind() const = 0;
  /// Runs statements without parameters (may hold several, separated by ';').
  virtual Result<void> exec(const std::string& sql) = 0;
  virtual Result<void> execute(const std::string& sql, const std::vector<Value>& params) = 0;
  virtual Result<std::vector<Row>> query(const std::string& sql,
                                         const std::vector<Value>& params = {}) = 0;
  /// False once the connection is known broken (then open a new one).
  virtual bool healthy() const = 0;
};

}  // namespace rig::records
