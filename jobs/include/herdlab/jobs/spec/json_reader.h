// Reads a JSON object field by field into typed values, collecting every problem (wrong
// type, unknown field) with its JSON pointer instead of stopping at the first. After the
// last read, finish() reports the fields nothing read (unknown fields are an error).
#pragma once

#include <cstdint>
#include <functional>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>

#include "herdlab/jobs/spec/problems.h"

namespace herdlab::jobs {

std::string jsonTypeName(const nlohmann::json& j);

// Parses a JSON document (a request body, a spec file): discarded if it is not JSON; throws
// ValidationError naming the pointer of a key given twice in one object, which nlohmann
// would otherwise take silently, the last one winning ({"kind": "evaluation", "kind":
// "sweep"} ran a sweep).
// What is wrong with `text` as a title (an experiment's name) or, with `multiline`, a
// description: empty or only spaces, more than `max_chars` characters (code points, not
// bytes), or holding control characters (C0 and C1; line breaks and tabs only if
// multiline) or the invisible ones that turn or hide text (U+200E-F, U+2028-9,
// U+202A-E, U+2066-9, U+FEFF). Empty if it is fine; `text` is valid UTF-8 (JSON's).
std::string textProblem(const std::string& text, std::size_t max_chars, bool multiline = false);
// An experiment's name (a title): characters at most.
inline constexpr std::size_t kMaxTitleChars = 200;

// Nesting deeper than kMaxJsonDepth is refused the same way.
inline constexpr std::size_t kMaxJsonDepth = 100;
nlohmann::json parseJsonDocument(const std::string& text);

// What the readers learn of each field's type and range as they read a spec, for GET
// /kinds: while a FieldShapes is alive on a thread, every read on that thread records the
// field it reads (present or not) at its JSON pointer, as a JSON Schema fragment:
// {"type": "integer", "minimum": 1, "maximum": 100000}, {"type": "array", "items": ...}.
class FieldShapes {
 public:
  FieldShapes();
  ~FieldShapes();
  FieldShapes(const FieldShapes&) = delete;
  FieldShapes& operator=(const FieldShapes&) = delete;
  // pointer -> shape, in the order first read
  const nlohmann::ordered_json& shapes() const { return shapes_; }
  // Records `shape` for `pointer` if a FieldShapes is alive on this thread (the first
  // shape recorded for a pointer stays).
  static void note(const std::string& pointer, nlohmann::ordered_json shape);

 private:
  nlohmann::ordered_json shapes_ = nlohmann::ordered_json::object();
  FieldShapes* outer_ = nullptr;
};

class ObjectReader {
 public:
  // `j` must be an object; if not, one problem is recorded and every read is a no-op.
  ObjectReader(const nlohmann::json& j, std::string pointer, Problems& problems);
  ObjectReader(const ObjectReader&) = delete;
  ObjectReader& operator=(const ObjectReader&) = delete;

  bool ok() const { return obj_ != nullptr; }
  bool has(const char* key) const;
  const std::string& pointer() const { return pointer_; }
  std::string pointerOf(const char* key) const { return pointer_ + "/" + key; }

  // Each leaves `out` unchanged when the field is absent; records a problem when it has
  // the wrong type. Return whether a value was read.
  bool number(const char* key, double& out);
  bool integer(const char* key, int& out, long lo = -2147483647L, long hi = 2147483647L);
  bool uint64(const char* key, std::uint64_t& out);
  bool boolean(const char* key, bool& out);
  bool string(const char* key, std::string& out);
  // The raw value, marked as read (nullptr if absent).
  const nlohmann::json* field(const char* key);
  // A nested object: calls `read` with a reader for it.
  void object(const char* key, const std::function<void(ObjectReader&)>& read);

  void problem(const std::string& pointer, std::string what);

  // Records every field that was not read as "unknown field" (docs/model.md §7); call it
  // once, after the last read. A second call records nothing more.
  void finish();

 private:
  const nlohmann::json* obj_ = nullptr;
  std::string pointer_;
  Problems& problems_;
  std::set<std::string> seen_;
  bool finished_ = false;
};

}  // namespace herdlab::jobs
