#include "herdlab/jobs/spec/world_json.h"

#include <algorithm>
#include <functional>
#include <vector>

#include "herdlab/jobs/spec/json_reader.h"

namespace herdlab::jobs {

using nlohmann::json;
namespace {

// The names of a world field that takes one of a few values, in enum order.
const std::vector<std::string>& choiceNames(const RegionShape*) {
  static const std::vector<std::string> names = {"square", "disk"};
  return names;
}
const std::vector<std::string>& choiceNames(const WalkOrder*) {
  static const std::vector<std::string> names = {"walk-motor-clamp", "motor-walk-clamp", "walk-clamp-motor",
                                                 "walk-clamp"};
  return names;
}

const std::vector<std::string>& choiceNames(const ContactSolver*) {
  static const std::vector<std::string> names = {"enki", "box2d"};
  return names;
}

std::string quotedList(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i)
    out += (i == 0 ? "\"" : i + 1 == names.size() ? " or \"" : ", \"") + names[i] + "\"";
  return out;
}

// The one list of world fields, the names of docs/model.md §7: visited to read, to write and to look up
// a field by path. V provides num(key, double&), choice(key, E&) for the enums above and
// group(key, fn).
template <class V>
void visitWorld(WorldConfig& w, V& v) {
  v.num("physics_dt", w.physics_dt_s);
  v.num("control_dt", w.control_dt_s);
  v.group("goal", [&] {
    v.num("x", w.goal.x_cm);
    v.num("y", w.goal.y_cm);
    v.num("radius", w.goal.radius_cm);
  });
  v.num("goal_region_radius", w.goal_region_radius_cm);
  v.group("body", [&] {
    v.num("radius", w.body.radius_cm);
    v.num("mass", w.body.mass_g);
  });
  v.num("wheel_base", w.wheel_base_cm);
  v.num("max_wheel_speed", w.max_wheel_speed_cm_s);
  v.num("motor_noise", w.motor_noise);
  v.num("sensor_half_angle", w.sensor_half_angle_deg);
  v.group("sensor_noise", [&] {
    v.num("goal_fp", w.sensor_noise.goal_fp);
    v.num("goal_fn", w.sensor_noise.goal_fn);
    v.num("element_fp", w.sensor_noise.element_fp);
    v.num("element_fn", w.sensor_noise.element_fn);
  });
  v.group("active", [&] {
    v.num("k_el", w.active.k_el);
    v.num("k_sh", w.active.k_sh);
    v.num("d_el", w.active.d_el_cm);
    v.num("d_sh", w.active.d_sh_cm);
    v.num("c1", w.active.c1);
    v.num("c2", w.active.c2);
    v.num("wheel_noise_std", w.active.wheel_noise_std_cm_s);
    v.num("speed", w.active.speed);
    v.choice("order", w.active.order);
  });
  v.group("passive", [&] {
    v.num("mu", w.passive.mu);
    v.num("viscous", w.passive.viscous_per_s);
  });
  v.group("restitution", [&] {
    v.num("mobile", w.restitution.mobile);
    v.num("goal", w.restitution.goal);
  });
  v.choice("contacts", w.contacts);
  v.group("init_region", [&] {
    v.choice("shape", w.init_region.shape);
    v.num("side", w.init_region.side_cm);
    v.num("radius", w.init_region.radius_cm);
    v.group("center", [&] {
      v.num("x", w.init_region.center_cm.x);
      v.num("y", w.init_region.center_cm.y);
    });
  });
}

struct Writer {
  std::vector<nlohmann::json*> stack;
  void num(const char* k, double& x) { (*stack.back())[k] = x; }
  template <class E>
  void choice(const char* k, E& e) {
    (*stack.back())[k] = choiceNames(&e)[static_cast<std::size_t>(e)];
  }
  template <class F>
  void group(const char* k, F&& f) {
    nlohmann::json& sub = (*stack.back())[k] = nlohmann::json::object();
    stack.push_back(&sub);
    f();
    stack.pop_back();
  }
};

struct Reader {
  std::vector<ObjectReader*> stack;
  void num(const char* k, double& x) { stack.back()->number(k, x); }
  template <class E>
  void choice(const char* k, E& e) {
    std::string name;
    if (!stack.back()->string(k, name)) return;
    const auto& names = choiceNames(&e);
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) {
        e = static_cast<E>(i);
        return;
      }
    stack.back()->problem(stack.back()->pointerOf(k), "must be " + quotedList(names) + ", got \"" + name + "\"");
  }
  template <class F>
  void group(const char* k, F&& f) {
    stack.back()->object(k, [&](ObjectReader& sub) {
      stack.push_back(&sub);
      f();
      stack.pop_back();
    });
  }
};

// Finds the field at a dotted path: a number, or one of a few names.
struct Finder {
  std::string target, prefix;
  double* number = nullptr;
  const std::vector<std::string>* names = nullptr;  // the choices, when the field is one
  std::function<void(std::size_t)> set_choice;
  void num(const char* k, double& x) {
    if (prefix + k == target) number = &x;
  }
  template <class E>
  void choice(const char* k, E& e) {
    if (prefix + k != target) return;
    names = &choiceNames(&e);
    set_choice = [&e](std::size_t i) { e = static_cast<E>(i); };
  }
  template <class F>
  void group(const char* k, F&& f) {
    const std::string saved = prefix;
    prefix += std::string(k) + ".";
    f();
    prefix = saved;
  }
};

}  // namespace

nlohmann::json worldToJson(const WorldConfig& world) {
  WorldConfig copy = world;
  nlohmann::json j = nlohmann::json::object();
  Writer w{{&j}};
  visitWorld(copy, w);
  return j;
}

void applyWorldJson(const nlohmann::json& j, WorldConfig& world, const std::string& pointer,
                    Problems& problems) {
  ObjectReader top(j, pointer, problems);
  if (!top.ok()) return;
  Reader r{{&top}};
  visitWorld(world, r);
  top.finish();
}

void validateWorld(const WorldConfig& world, const std::string& pointer, Problems& problems) {
  for (const FieldError& e : world.validate())
    problems.push_back({pointerFromDotted(pointer, e.field), e.problem});
}

std::optional<WorldField> worldField(const std::string& path) {
  WorldConfig probe;
  Finder f{path, "", nullptr, nullptr, {}};
  visitWorld(probe, f);
  if (f.number) return WorldField{};
  if (f.names) return WorldField{*f.names};
  return std::nullopt;
}

bool setWorldValue(WorldConfig& world, const std::string& path, const nlohmann::json& value) {
  Finder f{path, "", nullptr, nullptr, {}};
  visitWorld(world, f);
  if (f.number && value.is_number()) {
    *f.number = value.get<double>();
    return true;
  }
  if (f.names && value.is_string()) {
    const auto& names = *f.names;
    const auto it = std::find(names.begin(), names.end(), value.get<std::string>());
    if (it == names.end()) return false;
    f.set_choice(static_cast<std::size_t>(it - names.begin()));
    return true;
  }
  return false;
}

bool setWorldNumber(WorldConfig& world, const std::string& path, double value) {
  return setWorldValue(world, path, value);
}

}  // namespace herdlab::jobs
