#include "kvp/scene_problem.h"

#include <limits>
#include <map>
#include <sstream>
#include <vector>

#include "core/error.h"

namespace kvp {

namespace {

using knowledge::Domain;

class ProblemWriter {
 public:
  ProblemWriter(const Scene& scene, const Domain& domain, const SceneProblemOptions& options)
      : scene_(scene), domain_(domain), options_(options) {}

  std::string write() {
    int robot_type = requireType(options_.robot_type, "robot_type");
    int location_type = requireType(options_.location_type, "location_type");
    checkPredicate(options_.hand_empty, "hand_empty", robot_type);
    checkPredicate(options_.free, "free", location_type);
    checkPredicate(options_.rack, "rack", location_type);
    if (!options_.object_location.empty()) {
      int f = domain_.findFunction(options_.object_location);
      if (f < 0 || domain_.functions[static_cast<std::size_t>(f)].arg_types.size() != 1 ||
          !domain_.isSubtype(domain_.functions[static_cast<std::size_t>(f)].value_type, location_type)) {
        throw ValidationError("domain " + domain_.name + " has no function " + options_.object_location +
                              "(object): " + options_.location_type + " (SceneProblemOptions::object_location)");
      }
    }

    for (const auto& r : scene_.robots()) {
      for (const auto& m : r.manipulators) constant(m.name, robot_type, m.path);
    }
    for (const auto& l : scene_.locations()) constant(l.name, location_type, l.path);
    int sensor_type = options_.sensor_type.empty() ? -1 : domain_.findType(options_.sensor_type);
    if (sensor_type >= 0) {
      for (const auto& s : scene_.sensors()) constant(s.name, sensor_type, s.path);
    }
    // Arm locations: armAt(robot): location and the constant home, both or neither.
    bool arm_locations = false;
    if (!options_.arm_location.empty()) {
      int f = domain_.findFunction(options_.arm_location);
      int home = domain_.findConstant(options_.home_location);
      if (f >= 0) {
        const auto& decl = domain_.functions[static_cast<std::size_t>(f)];
        if (decl.arg_types.size() != 1 || !domain_.typesRelated(decl.arg_types[0], robot_type) ||
            !domain_.isSubtype(decl.value_type, location_type) || home < 0 ||
            !domain_.isSubtype(domain_.constants[static_cast<std::size_t>(home)].type, location_type)) {
          throw ValidationError("domain " + domain_.name + ": " + options_.arm_location + " must be a function(" +
                                options_.robot_type + "): " + options_.location_type + " with a constant " +
                                options_.home_location + ": " + options_.location_type +
                                " (SceneProblemOptions::arm_location, home_location)");
        }
        arm_locations = true;
        for (const auto& l : scene_.locations()) {
          if (l.name == options_.home_location) {
            fail(l.path + ".name", "'" + l.name + "' names where arms rest in domain " + domain_.name +
                                       "; a scene location cannot take that name");
          }
        }
      }
    }
    for (const auto& o : scene_.objects()) {
      const ObjectType& t = scene_.objectTypes()[static_cast<std::size_t>(o.type)];
      int type = domain_.findType(t.domain_type);
      if (type < 0) {
        fail(t.path + ".domain_type",
             "domain " + domain_.name + " has no type '" + t.domain_type + "' for objects of type '" + t.name + "'");
      }
      constant(o.name, type, o.path);
    }

    // Execution state: checked names, and which objects are in a hand.
    std::map<std::string, std::string> held_by;  // object -> manipulator
    for (const auto& [m, o] : options_.holding) {
      if (!scene_.findManipulator(m)) throw ValidationError("holding: no manipulator '" + m + "' in the scene");
      if (scene_.findObject(o) < 0) throw ValidationError("holding: no object '" + o + "' in the scene");
      if (!held_by.emplace(o, m).second) throw ValidationError("holding: '" + o + "' is in two hands");
      if (options_.in_hand.empty() || domain_.findPredicate(options_.in_hand) < 0) {
        throw ValidationError("domain " + domain_.name + " has no predicate " + options_.in_hand +
                              "(object, robot) (SceneProblemOptions::in_hand)");
      }
    }
    for (const auto& [m, l] : options_.arm_at) {
      if (!scene_.findManipulator(m)) throw ValidationError("arm_at: no manipulator '" + m + "' in the scene");
      if (l != options_.home_location && scene_.findLocation(l) < 0) {
        throw ValidationError("arm_at: no location '" + l + "' in the scene");
      }
      if (!arm_locations) throw ValidationError("arm_at: domain " + domain_.name + " has no " + options_.arm_location);
    }
    std::vector<std::string> init;
    for (const auto& r : scene_.robots()) {
      for (const auto& m : r.manipulators) {
        auto held = options_.holding.find(m.name);
        if (held != options_.holding.end()) {
          init.push_back("K(" + options_.in_hand + "(" + held->second + ", " + m.name + "))");
        } else if (!options_.hand_empty.empty()) {
          init.push_back("K(" + options_.hand_empty + "(" + m.name + "))");
        }
        if (arm_locations) {
          auto at = options_.arm_at.find(m.name);
          init.push_back("K(" + options_.arm_location + "(" + m.name +
                         ") = " + (at == options_.arm_at.end() ? options_.home_location : at->second) + ")");
        }
      }
    }
    std::vector<bool> occupied(scene_.locations().size(), false);
    for (const auto& o : scene_.objects()) {
      if (held_by.count(o.name)) continue;  // in a hand, not on the bar
      if (o.location < 0) {
        std::string nearest;
        double best = std::numeric_limits<double>::infinity();
        for (const auto& l : scene_.locations()) {
          double d = (l.pose.translation() - o.pose.translation()).norm();
          if (d < best) {
            best = d;
            nearest = l.name;
          }
        }
        std::ostringstream m;
        m << "'" << o.name << "' at [" << o.pose.translation().x() << ", " << o.pose.translation().y() << ", "
          << o.pose.translation().z() << "] stands at no named location";
        if (!nearest.empty()) m << " (nearest: '" << nearest << "', " << best << " m away)";
        m << "; give it 'at' or move it onto one";
        fail(o.path + ".pose", m.str());
      }
      occupied[static_cast<std::size_t>(o.location)] = true;
      if (!options_.object_location.empty()) {
        init.push_back("K(" + options_.object_location + "(" + o.name +
                       ") = " + scene_.locations()[static_cast<std::size_t>(o.location)].name + ")");
      }
    }
    for (std::size_t i = 0; i < scene_.locations().size(); ++i) {
      const auto& l = scene_.locations()[i];
      if (l.rack) {
        if (!options_.rack.empty()) init.push_back("K(" + options_.rack + "(" + l.name + "))");
      } else if (!occupied[i] && !options_.free.empty()) {
        init.push_back("K(" + options_.free + "(" + l.name + "))");
      }
    }
    if (!options_.rack.empty()) init.push_back("LCW(" + options_.rack + "(?l))");
    for (const auto& o : scene_.objects()) {
      const ObjectType& t = scene_.objectTypes()[static_cast<std::size_t>(o.type)];
      int type = domain_.findType(t.domain_type);
      for (const auto& [predicate, value] : o.attributes) {
        int p = domain_.findPredicate(predicate);
        std::string path = o.path + ".attributes." + predicate;
        if (p < 0) fail(path, "domain " + domain_.name + " has no predicate '" + predicate + "'");
        const auto& decl = domain_.predicates[static_cast<std::size_t>(p)];
        if (decl.arg_types.size() != 1 || !domain_.isSubtype(type, decl.arg_types[0])) {
          fail(path, "'" + predicate + "' of domain " + domain_.name + " does not take one " + t.domain_type +
                         " (it takes " + std::to_string(decl.arg_types.size()) + " argument(s))");
        }
        init.push_back(std::string("K(") + (value ? "" : "!") + predicate + "(" + o.name + "))");
      }
    }

    std::ostringstream out;
    std::string name = options_.problem_name.empty() ? scene_.name() : options_.problem_name;
    out << "# generated from scene '" << scene_.name() << "' (" << scene_.file() << ", version " << scene_.version()
        << ")\n";
    out << "problem " << name << " for " << domain_.name << "\n";
    if (!groups_.empty()) {
      out << "\nobjects:\n";
      for (std::size_t g = 0; g < groups_.size(); ++g) {
        out << "  ";
        for (std::size_t i = 0; i < groups_[g].names.size(); ++i) out << (i ? ", " : "") << groups_[g].names[i];
        out << ": " << domain_.types[static_cast<std::size_t>(groups_[g].type)].name
            << (g + 1 < groups_.size() ? ";" : "") << "\n";
      }
    }
    if (!init.empty()) {
      out << "\ninit:\n";
      for (std::size_t i = 0; i < init.size(); ++i) out << "  " << init[i] << (i + 1 < init.size() ? "," : "") << "\n";
    }
    std::string goal = goalText(held_by);
    if (!goal.empty()) out << "\ngoal: " << goal << "\n";
    return out.str();
  }

 private:
  [[noreturn]] void fail(const std::string& path, const std::string& message) const {
    throw ValidationError(message, Location{scene_.file(), 0, 0, path});
  }

  // options.goal, with the conjuncts of options.stay_unless when it is set.
  std::string goalText(const std::map<std::string, std::string>& held_by) const {
    if (options_.stay_unless.empty()) return options_.goal;
    const std::string& p = options_.stay_unless;
    int predicate = domain_.findPredicate(p);
    if (predicate < 0 || domain_.predicates[static_cast<std::size_t>(predicate)].arg_types.size() != 1) {
      throw ValidationError("domain " + domain_.name + " has no unary predicate '" + p +
                            "' (SceneProblemOptions::stay_unless)");
    }
    if (options_.object_location.empty()) {
      throw ValidationError("stay_unless needs the object-location function (SceneProblemOptions::object_location)");
    }
    std::string base = options_.goal;
    if (base.empty()) {
      if (!domain_.goal) {
        throw ValidationError("domain " + domain_.name + " has no goal and none was given (SceneProblemOptions::goal)");
      }
      base = knowledge::formulaToString(domain_, *domain_.goal);
    }
    const int arg_type = domain_.predicates[static_cast<std::size_t>(predicate)].arg_types[0];
    std::string goal = "(" + base + ")";
    for (const auto& o : scene_.objects()) {
      const int type = domain_.findType(scene_.objectTypes()[static_cast<std::size_t>(o.type)].domain_type);
      if (held_by.count(o.name) || !domain_.isSubtype(type, arg_type)) continue;
      goal += "\n  & (K(" + options_.object_location + "(" + o.name +
              ") = " + scene_.locations()[static_cast<std::size_t>(o.location)].name + ") | K(" + p + "(" + o.name +
              ")))";
    }
    return goal;
  }

  int requireType(const std::string& name, const char* option) const {
    int t = domain_.findType(name);
    if (t < 0) {
      throw ValidationError("domain " + domain_.name + " has no type '" + name + "' (SceneProblemOptions::" + option +
                            ")");
    }
    return t;
  }
  void checkPredicate(const std::string& name, const char* option, int arg_type) const {
    if (name.empty()) return;
    int p = domain_.findPredicate(name);
    if (p < 0 || domain_.predicates[static_cast<std::size_t>(p)].arg_types.size() != 1 ||
        !domain_.typesRelated(domain_.predicates[static_cast<std::size_t>(p)].arg_types[0], arg_type)) {
      throw ValidationError("domain " + domain_.name + " has no predicate " + name + "(" +
                            domain_.types[static_cast<std::size_t>(arg_type)].name +
                            ") (SceneProblemOptions::" + option + ")");
    }
  }

  // A scene name as a constant of `type`: declared by the domain (its type
  // must fit), else listed under objects:.
  void constant(const std::string& name, int type, const std::string& path) {
    int c = domain_.findConstant(name);
    if (c >= 0) {
      int declared = domain_.constants[static_cast<std::size_t>(c)].type;
      if (!domain_.isSubtype(declared, type)) {
        fail(path + ".name", "'" + name + "' is a constant of type " +
                                 domain_.types[static_cast<std::size_t>(declared)].name + " in domain " + domain_.name +
                                 ", not a " + domain_.types[static_cast<std::size_t>(type)].name);
      }
      return;
    }
    for (auto& g : groups_) {
      if (g.type == type) {
        g.names.push_back(name);
        return;
      }
    }
    groups_.push_back({type, {name}});
  }

  struct Group {
    int type;
    std::vector<std::string> names;
  };
  const Scene& scene_;
  const Domain& domain_;
  const SceneProblemOptions& options_;
  std::vector<Group> groups_;
};

}  // namespace

std::string sceneProblemText(const Scene& scene, const knowledge::Domain& domain, const SceneProblemOptions& options) {
  return ProblemWriter(scene, domain, options).write();
}

knowledge::Task sceneTask(const Scene& scene, const knowledge::Domain& domain, const SceneProblemOptions& options,
                          std::string* problem_text) {
  std::string text = sceneProblemText(scene, domain, options);
  knowledge::Task task{domain, {}};
  std::optional<knowledge::Problem> p = knowledge::parseInto(task.domain, text, scene.file() + " (problem)");
  KVP_ASSERT(p.has_value(), "the problem text of a scene holds a problem");
  task.problem = std::move(*p);
  if (!task.problem.goal && !task.domain.goal) {
    throw ValidationError("domain " + domain.name + " has no goal and none was given (SceneProblemOptions::goal)");
  }
  if (problem_text) *problem_text = std::move(text);
  return task;
}

}  // namespace kvp
