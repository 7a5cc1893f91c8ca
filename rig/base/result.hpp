#pragma once
// Errors as values: every fallible operation in the rig returns `rig::Result<T>`.
//
// An `Error` carries a `std::error_code` (what kind of failure, for code to branch on) and a
// message a person can act on (what failed, with which values, and what to do about it). Driver
// errors from libraries keep their own category (libmodbus's errno values, for example); the
// rig's own failures use `rig::Errc`.
//
// Worked example:
//
//   rig::Result<double> parse_rate(std::string_view text) {
//     double value = 0;
//     if (!to_double(text, value))
//       return rig::Error(rig::Errc::invalid_argument,
//                         "rate '" + std::string(text) + "' is not a number; give degrees/s");
//     return value;
//   }
//
//   auto rate = parse_rate("12.5");
//   if (!rate) { std::cerr << rate.error().message() << '\n'; return 2; }
//   use(*rate);
//
//   // Adding context while passing an error up keeps the original code:
//   auto moved = table.move_to(...);
//   if (!moved) return moved.error().context("moving to the roll = 180 pose");
//   // message: "moving to the roll = 180 pose: target outside travel (reject code 2)"
//
//   // Passing an error up unchanged, the one shorthand for it (RIG_TRY / RIG_ASSIGN below):
//   rig::Result<Limits> read_limits(const yamlcfg::Section& s) {
//     Limits l;
//     RIG_TRY(s.only({"min_deg", "max_deg"}));              // Result<void>, or any Result
//     RIG_ASSIGN(l.min_deg, s.get<double>("min_deg", -90));  // into an existing variable
//     RIG_ASSIGN(auto max, s.get<double>("max_deg", 90));     // or a new one
//     l.max_deg = max;
//     return l;
//   }
#include <cassert>
#include <string>
#include <system_error>
#include <type_traits>
#include <utility>
#include <variant>

namespace rig {

/// The rig's own error kinds. Values are stable: they appear in logs and in the control API.
enum class Errc {
  ok = 0,
  invalid_argument = 1,  ///< bad input from a person or a file; fix the input
  out_of_range = 2,      ///< a value beyond a limit (travel, rate, misalignment limit, ...)
  timeout = 3,           ///< no answer within the deadline
  disconnected = 4,      ///< the link is down
  protocol = 5,          ///< the peer answered something docs/icd.md does not allow
  rejected = 6,          ///< the device refused the command (reject code, SDO abort, ...)
  device_fault = 7,      ///< the device reports a fault (axis fault, e-stop, sensor fault)
  unsafe = 8,            ///< the safety supervisor refused or stopped it
  aborted = 9,           ///< the operator or a signal aborted it
  busy = 10,             ///< someone else owns the resource
  not_found = 11,        ///< no such object, session, file, ...
  unobservable = 12,     ///< the data cannot determine the requested quantity
  io = 13,               ///< a file or socket operation failed
  failed = 14,           ///< anything else
};

const std::error_category& rig_category() noexcept;

inline std::error_code make_error_code(Errc e) noexcept {
  return {static_cast<int>(e), rig_category()};
}

}  // namespace rig

template <>
struct std::is_error_code_enum<rig::Errc> : std::true_type {};

namespace rig {

inline const std::error_category& rig_category() noexcept {
  struct Category final : std::error_category {
    const char* name() const noexcept override { return "rig"; }
    std::string message(int value) const override {
      switch (static_cast<Errc>(value)) {
        case Errc::ok:
          return "ok";
        case Errc::invalid_argument:
          return "invalid argument";
        case Errc::out_of_range:
          return "out of range";
        case Errc::timeout:
          return "timed out";
        case Errc::disconnected:
          return "disconnected";
        case Errc::protocol:
          return "protocol error";
        case Errc::rejected:
          return "rejected by the device";
        case Errc::device_fault:
          return "device fault";
        case Errc::unsafe:
          return "refused by the safety supervisor";
        case Errc::aborted:
          return "aborted";
        case Errc::busy:
          return "busy";
        case Errc::not_found:
          return "not found";
        case Errc::unobservable:
          return "not observable";
        case Errc::io:
          return "input/output error";
        case Errc::failed:
          return "failed";
      }
      return "unknown rig error";
    }
  };
  static const Category category;
  return category;
}

/// A failure: a code to branch on and a message for a person.
class Error {
 public:
  Error(std::error_code code, std::string message) : code_(code), message_(std::move(message)) {}
  Error(Errc code, std::string message) : Error(make_error_code(code), std::move(message)) {}

  const std::error_code& code() const noexcept { return code_; }
  const std::string& message() const noexcept { return message_; }

  /// The same error with "what: " in front of its message, for passing it up a level.
  [[nodiscard]] Error context(const std::string& what) const {
    return Error(code_, what + ": " + message_);
  }

  bool operator==(Errc e) const noexcept { return code_ == make_error_code(e); }

 private:
  std::error_code code_;
  std::string message_;
};

/// A value of type T, or an Error. `Result<void>` holds nothing on success.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(const T& value) : state_(value) {}
  Result(T&& value) : state_(std::move(value)) {}
  Result(Error error) : state_(std::move(error)) {}
  template <class U>
  requires(std::is_constructible_v<T, U&&> && !std::is_same_v<std::decay_t<U>, Result> &&
           !std::is_same_v<std::decay_t<U>, Error> && !std::is_same_v<std::decay_t<U>, T>)
      Result(U&& value)
      : state_(std::in_place_index<0>, std::forward<U>(value)) {}

  bool ok() const noexcept { return state_.index() == 0; }
  explicit operator bool() const noexcept { return ok(); }

  T& value() & {
    assert(ok());
    return std::get<0>(state_);
  }
  const T& value() const& {
    assert(ok());
    return std::get<0>(state_);
  }
  T&& value() && {
    assert(ok());
    return std::get<0>(std::move(state_));
  }
  const Error& error() const& {
    assert(!ok());
    return std::get<1>(state_);
  }

  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  template <class U>
  T value_or(U&& fallback) const& {
    return ok() ? value() : static_cast<T>(std::forward<U>(fallback));
  }

 private:
  std::variant<T, Error> state_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), ok_(false) {}

  bool ok() const noexcept { return ok_; }
  explicit operator bool() const noexcept { return ok_; }
  const Error& error() const& {
    assert(!ok_);
    return error_;
  }

 private:
  Error error_{Errc::ok, {}};
  bool ok_ = true;
};

/// Success of a `Result<void>`: `return rig::ok();`
inline Result<void> ok() {
  return {};
}

}  // namespace rig

/// RIG_TRY(expr): evaluates `expr` (a Result of any type) and returns its error from the
/// enclosing function, which must return a Result; the value, if any, is dropped.
///   RIG_TRY(section.only({"axes", "limits"}));
#define RIG_TRY(...)                                      \
  do {                                                    \
    auto&& rig_try_result_ = (__VA_ARGS__);               \
    if (!rig_try_result_) return rig_try_result_.error(); \
  } while (0)

/// RIG_ASSIGN(lhs, expr): evaluates `expr` (a Result<T>), returns its error from the enclosing
/// function, or moves its value into `lhs`: a new variable (`auto v`) or an existing one
/// (`c.axes`). It is several statements: use it inside a block, at most once a line.
///   RIG_ASSIGN(auto doc, json_input::parse(text, "result.json"));
///   RIG_ASSIGN(config.watchdog_ms, s.get<int>("watchdog_ms", 500));
#define RIG_ASSIGN(lhs, ...) \
  RIG_ASSIGN_IMPL_(RIG_RESULT_CONCAT_(rig_assign_result_, __LINE__), lhs, __VA_ARGS__)
#define RIG_ASSIGN_IMPL_(result, lhs, ...) \
  auto result = (__VA_ARGS__);             \
  if (!result) return result.error();      \
  lhs = std::move(*result)
#define RIG_RESULT_CONCAT_(a, b) RIG_RESULT_CONCAT_INNER_(a, b)
#define RIG_RESULT_CONCAT_INNER_(a, b) a##b
