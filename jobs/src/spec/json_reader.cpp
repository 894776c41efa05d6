#include "herdlab/jobs/spec/json_reader.h"

#include <cmath>
#include <cstdio>
#include <optional>
#include <set>
#include <vector>

namespace herdlab::jobs {

using nlohmann::json;

namespace {
// A key as a JSON pointer's token (RFC 6901): ~ and / escaped
std::string pointerToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}
}  // namespace

std::string textProblem(const std::string& text, std::size_t max_chars, bool multiline) {
  std::size_t chars = 0;
  bool visible = false;
  for (std::size_t i = 0; i < text.size();) {
    const auto byte = static_cast<unsigned char>(text[i]);
    const std::size_t len = byte < 0x80 ? 1 : byte < 0xE0 ? 2 : byte < 0xF0 ? 3 : 4;
    char32_t cp = len == 1 ? byte : byte & (0x7F >> len);
    for (std::size_t k = 1; k < len && i + k < text.size(); ++k) cp = (cp << 6) | (static_cast<unsigned char>(text[i + k]) & 0x3F);
    i += len;
    ++chars;
    const bool line = cp == U'\n' || cp == U'\t' || cp == U'\r';
    if ((cp < 0x20 && !(multiline && line)) || (cp >= 0x7F && cp <= 0x9F))
      return "must not hold control characters (U+" + [&] {
        char hex[8];
        std::snprintf(hex, sizeof hex, "%04X", static_cast<unsigned>(cp));
        return std::string(hex);
      }() + (multiline ? "; line breaks and tabs are fine)" : ", e.g. a line break, tab or NUL)");
    if (cp == 0x200E || cp == 0x200F || cp == 0x2028 || cp == 0x2029 || (cp >= 0x202A && cp <= 0x202E) ||
        (cp >= 0x2066 && cp <= 0x2069) || cp == 0xFEFF)
      return "must not hold invisible characters that turn or hide text (U+200E-F, U+2028-9, U+202A-E, U+2066-9, U+FEFF)";
    if (cp != U' ' && !line && cp != 0xA0 && cp != 0x3000) visible = true;
  }
  if (!visible) return "must not be empty or only spaces";
  if (chars > max_chars) return "must be at most " + std::to_string(max_chars) + " characters, got " + std::to_string(chars);
  return {};
}

json parseJsonDocument(const std::string& text) {
  // where the parser is: per open object its keys so far and the current one, per open
  // array the number of elements it has
  struct Frame {
    bool object = false;
    std::set<std::string> keys;
    std::string key;
    std::size_t elements = 0;
  };
  std::vector<Frame> open;
  std::optional<std::string> twice;
  const auto element_ended = [&] {
    if (!open.empty() && !open.back().object) ++open.back().elements;
  };
  const auto pointer_here = [&] {
    std::string pointer;
    for (const Frame& g : open) {
      pointer += '/';  // (not "/" + ...: GCC 12 warns -Wrestrict about that, a false positive)
      pointer += g.object ? pointerToken(g.key) : std::to_string(g.elements);
    }
    return pointer;
  };
  // nesting beyond any document of herdlab's: a deep one would overflow the stack of
  // whatever recurses over it later (an error message's dump() did, at depth 200,000)
  const auto opened = [&](bool object) {
    if (open.size() >= kMaxJsonDepth)
      throw ValidationError({{pointer_here(), "is nested deeper than " + std::to_string(kMaxJsonDepth) + " levels"}});
    open.push_back({object, {}, {}, 0});
  };
  const json::parser_callback_t callback = [&](int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: opened(true); break;
      case json::parse_event_t::array_start: opened(false); break;
      case json::parse_event_t::key: {
        Frame& f = open.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second && !twice) twice = pointer_here();
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        open.pop_back();
        element_ended();
        break;
      case json::parse_event_t::value: element_ended(); break;
    }
    return true;
  };
  json j = json::parse(text, callback, false);
  if (!j.is_discarded() && twice) throw ValidationError({{*twice, "is given twice in its object (each key once)"}});
  return j;
}

std::string jsonTypeName(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "an integer";
    case json::value_t::number_float: return "a number";
    case json::value_t::string: return "a string";
    case json::value_t::array: return "an array";
    case json::value_t::object: return "an object";
    default: return "an unsupported value";
  }
}

ObjectReader::ObjectReader(const json& j, std::string pointer, Problems& problems)
    : pointer_(std::move(pointer)), problems_(problems) {
  if (j.is_object())
    obj_ = &j;
  else
    problems_.push_back({pointer_.empty() ? "" : pointer_, "must be an object, got " + jsonTypeName(j)});
}

void ObjectReader::finish() {
  if (!obj_ || finished_) return;
  finished_ = true;
  for (auto it = obj_->begin(); it != obj_->end(); ++it)
    if (!seen_.count(it.key()))
      problems_.push_back({pointer_ + "/" + pointerToken(it.key()), "unknown field '" + it.key() + "'"});
}

bool ObjectReader::has(const char* key) const { return obj_ && obj_->contains(key); }

const json* ObjectReader::field(const char* key) {
  if (!obj_) return nullptr;
  auto it = obj_->find(key);
  if (it == obj_->end()) return nullptr;
  seen_.insert(key);
  return &*it;
}

void ObjectReader::problem(const std::string& pointer, std::string what) {
  problems_.push_back({pointer, std::move(what)});
}

namespace {
thread_local FieldShapes* shapes_here = nullptr;
}  // namespace

FieldShapes::FieldShapes() : outer_(shapes_here) { shapes_here = this; }
FieldShapes::~FieldShapes() { shapes_here = outer_; }

void FieldShapes::note(const std::string& pointer, nlohmann::ordered_json shape) {
  if (shapes_here && !shapes_here->shapes_.contains(pointer)) shapes_here->shapes_[pointer] = std::move(shape);
}

bool ObjectReader::number(const char* key, double& out) {
  FieldShapes::note(pointerOf(key), {{"type", "number"}});
  const json* v = field(key);
  if (!v) return false;
  if (!v->is_number()) {
    problem(pointerOf(key), "must be a number, got " + jsonTypeName(*v));
    return false;
  }
  out = v->get<double>();
  return true;
}

bool ObjectReader::integer(const char* key, int& out, long lo, long hi) {
  FieldShapes::note(pointerOf(key), {{"type", "integer"}, {"minimum", lo}, {"maximum", hi}});
  const json* v = field(key);
  if (!v) return false;
  double d = 0;
  if (v->is_number_integer() || v->is_number_unsigned()) {
    d = v->get<double>();
  } else if (v->is_number_float() && std::floor(v->get<double>()) == v->get<double>()) {
    d = v->get<double>();
  } else {
    // say the number itself: "must be an integer, got a number" said nothing of 2.5
    problem(pointerOf(key), "must be a whole number, got " + (v->is_number() ? v->dump() : jsonTypeName(*v)));
    return false;
  }
  if (d < static_cast<double>(lo) || d > static_cast<double>(hi)) {
    problem(pointerOf(key), "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                "], got " + v->dump());
    return false;
  }
  out = static_cast<int>(d);
  return true;
}

bool ObjectReader::uint64(const char* key, std::uint64_t& out) {
  FieldShapes::note(pointerOf(key), {{"type", "integer"}, {"minimum", 0}, {"maximum", 18446744073709551615ULL}});
  const json* v = field(key);
  if (!v) return false;
  if (v->is_number_unsigned() || (v->is_number_integer() && v->get<long long>() >= 0)) {
    out = v->get<std::uint64_t>();
    return true;
  }
  if (v->is_number_float() && v->get<double>() >= 18446744073709551615.0)
    problem(pointerOf(key), "must be a whole number up to 18446744073709551615 (2^64 - 1); this one is larger");
  else
    problem(pointerOf(key), "must be a whole number from 0 to 18446744073709551615 (2^64 - 1), got " + (v->is_number() ? v->dump() : jsonTypeName(*v)));
  return false;
}

bool ObjectReader::boolean(const char* key, bool& out) {
  FieldShapes::note(pointerOf(key), {{"type", "boolean"}});
  const json* v = field(key);
  if (!v) return false;
  if (!v->is_boolean()) {
    problem(pointerOf(key), "must be true or false, got " + jsonTypeName(*v));
    return false;
  }
  out = v->get<bool>();
  return true;
}

bool ObjectReader::string(const char* key, std::string& out) {
  FieldShapes::note(pointerOf(key), {{"type", "string"}});
  const json* v = field(key);
  if (!v) return false;
  if (!v->is_string()) {
    problem(pointerOf(key), "must be a string, got " + jsonTypeName(*v));
    return false;
  }
  out = v->get<std::string>();
  return true;
}

void ObjectReader::object(const char* key, const std::function<void(ObjectReader&)>& read) {
  const json* v = field(key);
  if (!v) return;
  ObjectReader sub(*v, pointerOf(key), problems_);
  if (!sub.ok()) return;
  read(sub);
  sub.finish();
}

}  // namespace herdlab::jobs
