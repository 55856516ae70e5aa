// Errors as values: every fallible core function returns Expected<T>, a value or an Error whose
// message names the input (file, mesh, label, face, border). The core builds with -fno-exceptions,
// so nothing here throws; misuse (reading the value of an error, or the error of a value) is caught
// by assert.
#pragma once

#include <cassert>
#include <string>
#include <vector>
#include <type_traits>
#include <utility>

namespace icomp {

enum class ErrorCode {
  InvalidArgument,  // a parameter or option is out of range
  Io,               // a file cannot be opened, read or written
  Parse,            // a file's content is malformed
  Topology,         // a mesh is not what a stage needs (non-manifold, open, several loops, ...)
  Collection,       // meshes, labels or slots do not fit together
  Numerical,        // a solve failed or diverged
  Cancelled,        // the progress callback asked to stop
};

inline const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::InvalidArgument: return "invalid argument";
    case ErrorCode::Io: return "i/o error";
    case ErrorCode::Parse: return "parse error";
    case ErrorCode::Topology: return "topology error";
    case ErrorCode::Collection: return "collection error";
    case ErrorCode::Numerical: return "numerical error";
    case ErrorCode::Cancelled: return "cancelled";
  }
  return "error";
}

struct Error {
  ErrorCode code = ErrorCode::InvalidArgument;
  std::string message;
  // The collection mesh the error is about, where a stage knows it (-1: the whole run), and the
  // border or slot of that mesh it is about, by name, where only that part failed. build_kit
  // leaves that mesh out of just those slots (or out of the kit) and goes on with the others.
  int mesh = -1;
  std::string border, slot;
  // Other meshes the same stage failed on, each as its own error: build_kit leaves them all out in
  // one go instead of running the stages again for every one (a 100-mesh build met four in turn).
  std::vector<Error> more;

  // Prefixes context ("file.off: ") so errors raised deep inside keep naming their input.
  Error with_context(const std::string& context) const { return {code, context + ": " + message, mesh, border, slot, more}; }
  Error about_mesh(int m) const { return {code, message, m, border, slot, more}; }
  Error about_border(const std::string& name) const { return {code, message, mesh, name, slot, more}; }
  Error about_slot(const std::string& name) const { return {code, message, mesh, border, name, more}; }
};

inline Error make_error(ErrorCode code, std::string message) { return {code, std::move(message), -1, {}, {}, {}}; }

// What Expected::error() gives for a value where assert is compiled out (NDEBUG): a fixed error
// instead of whatever the value's storage holds, so that a check that reads error() of a result it
// expected to fail fails, rather than reading garbage.
inline const Error& error_of_a_value() {
  static const Error none{ErrorCode::InvalidArgument, "(no error: the result holds a value)", -1, {}, {}, {}};
  return none;
}

template <class T>
class [[nodiscard]] Expected {
 public:
  Expected(const T& value) : ok_(true) { new (&value_) T(value); }
  Expected(T&& value) : ok_(true) { new (&value_) T(std::move(value)); }
  Expected(Error error) : ok_(false) { new (&error_) Error(std::move(error)); }
  Expected(const Expected& other) : ok_(other.ok_) {
    if (ok_) new (&value_) T(other.value_);
    else new (&error_) Error(other.error_);
  }
  Expected(Expected&& other) noexcept : ok_(other.ok_) {
    if (ok_) new (&value_) T(std::move(other.value_));
    else new (&error_) Error(std::move(other.error_));
  }
  Expected& operator=(Expected other) noexcept {
    destroy();
    ok_ = other.ok_;
    if (ok_) new (&value_) T(std::move(other.value_));
    else new (&error_) Error(std::move(other.error_));
    return *this;
  }
  ~Expected() { destroy(); }

  bool has_value() const { return ok_; }
  explicit operator bool() const { return ok_; }

  T& value() & { assert(ok_ && "Expected::value() on an error"); return value_; }
  const T& value() const& { assert(ok_ && "Expected::value() on an error"); return value_; }
  T&& value() && { assert(ok_ && "Expected::value() on an error"); return std::move(value_); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  const Error& error() const {
    assert(!ok_ && "Expected::error() on a value");
    return ok_ ? error_of_a_value() : error_;
  }

 private:
  void destroy() {
    if (ok_) value_.~T();
    else error_.~Error();
  }
  bool ok_;
  union {
    T value_;
    Error error_;
  };
};

// Expected<void>: success or an Error.
template <>
class [[nodiscard]] Expected<void> {
 public:
  Expected() = default;
  Expected(Error error) : ok_(false), error_(std::move(error)) {}
  bool has_value() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const Error& error() const {
    assert(!ok_ && "Status::error() on success");
    return ok_ ? error_of_a_value() : error_;
  }

 private:
  bool ok_ = true;
  Error error_;
};

using Status = Expected<void>;

}  // namespace icomp

#define ICOMP_CONCAT_INNER(a, b) a##b
#define ICOMP_CONCAT(a, b) ICOMP_CONCAT_INNER(a, b)

// ICOMP_TRY(status_expr): return the error of a Status/Expected from the enclosing function.
#define ICOMP_TRY(expr)                                         \
  do {                                                          \
    auto&& icomp_try_result_ = (expr);                          \
    if (!icomp_try_result_) return icomp_try_result_.error();   \
  } while (0)

// ICOMP_TRY_ASSIGN(decl, expr): `decl = value of expr`, or return its error.
#define ICOMP_TRY_ASSIGN(decl, expr)                                        \
  auto ICOMP_CONCAT(icomp_try_, __LINE__) = (expr);                         \
  if (!ICOMP_CONCAT(icomp_try_, __LINE__))                                  \
    return ICOMP_CONCAT(icomp_try_, __LINE__).error();                      \
  decl = std::move(*ICOMP_CONCAT(icomp_try_, __LINE__))
