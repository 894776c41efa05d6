#include "herdlab/jobs/spec/json_reader.h"

#include <cmath>

namespace herdlab::jobs {

using nlohmann::json;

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
      problems_.push_back({pointer_ + "/" + it.key(), "unknown field '" + it.key() + "'"});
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

bool ObjectReader::number(const char* key, double& out) {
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
  const json* v = field(key);
  if (!v) return false;
  double d = 0;
  if (v->is_number_integer() || v->is_number_unsigned()) {
    d = v->get<double>();
  } else if (v->is_number_float() && std::floor(v->get<double>()) == v->get<double>()) {
    d = v->get<double>();
  } else {
    problem(pointerOf(key), "must be an integer, got " + jsonTypeName(*v));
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
  const json* v = field(key);
  if (!v) return false;
  if (v->is_number_unsigned() || (v->is_number_integer() && v->get<long long>() >= 0)) {
    out = v->get<std::uint64_t>();
    return true;
  }
  problem(pointerOf(key), "must be a non-negative integer (up to 2^64 - 1), got " + v->dump());
  return false;
}

bool ObjectReader::boolean(const char* key, bool& out) {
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
