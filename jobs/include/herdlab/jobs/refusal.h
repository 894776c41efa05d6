// Why a request about stored experiments was not done: what an HTTP route answers as
// 404, 409 or 400 and the command line prints. The service and the results readers give
// one instead of a bool, so every caller tells a user the same thing.
#pragma once

#include <string>
#include <utility>
#include <variant>

namespace herdlab::jobs {

struct Refusal {
  enum class Kind {
    kNotFound,   // no such experiment (or cell, trial, run)
    kConflict,   // it is in a state that does not allow it (done, running, ...)
    kInvalid,    // a value the caller gave cannot be used for it (`field` names it)
    kStopped,    // the caller went away or the process is stopping
  };
  Kind kind = Kind::kConflict;
  std::string message;
  std::string field;  // kInvalid: the parameter
};

// A value, or why there is none.
template <class T>
class Outcome {
 public:
  Outcome(T value) : v_(std::move(value)) {}
  Outcome(Refusal refusal) : v_(std::move(refusal)) {}
  explicit operator bool() const { return v_.index() == 0; }
  T& operator*() { return std::get<0>(v_); }
  const T& operator*() const { return std::get<0>(v_); }
  T* operator->() { return &std::get<0>(v_); }
  const T* operator->() const { return &std::get<0>(v_); }
  const Refusal& refusal() const { return std::get<1>(v_); }

 private:
  std::variant<T, Refusal> v_;
};

}  // namespace herdlab::jobs
