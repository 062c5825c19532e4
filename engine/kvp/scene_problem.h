#pragma once
// A Scene as a knowledge-level planning problem: its manipulators, locations
// and objects become constants of the domain's types, what the scene knows
// goes into the initial knowledge, and what it does not know (an object's
// attributes the scene leaves out, e.g. whether a bottle is empty) is left
// for sensing. The same domain file then serves any scene.
//
// The problem is produced as KVP-notation text (docs/language.md) and read
// back with the domain's own parser, so that every fact is type-checked
// exactly as a hand-written problem would be, and the text can be printed
// and kept next to a plan. sceneTask does both steps.
//
// Initial knowledge, with the names of SceneProblemOptions (bartender defaults):
//   K(handEmpty(m))              every manipulator m
//   K(getObjectLocation(o) = l)  every object o at location l
//   K(free(l))                   every non-rack location with no object
//   K(rack(l)), LCW(rack(?l))    the rack locations, and that they are all
//   K(p(o)) / K(!p(o))           each known attribute p of object o
//   K(armAt(m) = home)           every manipulator m, when the domain has
//                                the function armAt(robot): location and the
//                                constant home (arms start at home)
// Sensors become constants of the sensor type when the domain declares it.
// Arms and objects named in arm_at / holding must exist (ValidationError).
// A scene name equal to a constant the domain declares (the bartender's
// `dishwasher`) is that constant; its type must fit.
// The problem has no goal (the domain's goal applies unless options.goal or
// options.stay_unless is set) and no extern-table: an ExternRegistry over the scene answers externs.

#include <map>
#include <string>

#include "knowledge/domain.h"
#include "knowledge/parser.h"
#include "kvp/scene.h"

namespace kvp {

struct SceneProblemOptions {
  std::string problem_name;  // default: the scene's name
  // Domain types of the constants.
  std::string robot_type = "robot";        // manipulators
  std::string location_type = "location";  // named locations
  // Domain symbols of the initial facts; an empty name leaves that fact out.
  std::string hand_empty = "handEmpty";               // predicate(robot)
  std::string object_location = "getObjectLocation";  // function(object): location
  std::string free = "free";                          // predicate(location)
  std::string rack = "rack";                          // predicate(location), with LCW
  // Optional: used only when the domain declares them.
  std::string sensor_type = "sensor";  // sensors
  std::string arm_location = "armAt";  // function(robot): location, where a hand is parked
  std::string home_location = "home";  // the constant location of an arm at its home configuration
  std::string in_hand = "inHand";      // predicate(object, robot)
  // Where execution stands, for replanning from the middle of a plan: the
  // place of each arm (a location, or home_location; default home) and the
  // object each arm holds (K(inHand(o, m)), not K(handEmpty(m)); the
  // object's own place in the scene is then ignored).
  std::map<std::string, std::string> arm_at;   // manipulator -> location
  std::map<std::string, std::string> holding;  // manipulator -> object
  // A goal in KVP notation ("goal: ..." is added), or empty for the domain's goal.
  std::string goal;
  // A unary predicate p (e.g. isEmptyBottle), or empty: objects stay where
  // they are unless known p. The goal (`goal`, or the domain's) gets, for
  // every object on the bar that p applies to, the conjunct
  //   K(getObjectLocation(o) = its place) | K(p(o))
  // so that a bartender plan leaves full bottles where they stand. Objects
  // in a hand (`holding`) have no place to keep and get none.
  std::string stay_unless;
};

// The problem as KVP-notation text, for `domain` (which must declare the
// types and symbols the options name).
// @throws kvp::ValidationError with the scene file and the JSON path of the
//   offending entry: an object type whose domain_type the domain lacks, an
//   attribute that is not a unary predicate of a fitting type, an object at
//   no named location, a scene name that clashes with a domain constant of
//   another type; or (no path) a type or symbol of the options the domain lacks.
std::string sceneProblemText(const Scene& scene, const knowledge::Domain& domain,
                             const SceneProblemOptions& options = {});

// The domain with the scene's constants appended, and the problem (parsed
// from sceneProblemText, which goes to `problem_text` when given; errors in
// that text, which would be bugs, are the parser's ParseError/TypeError
// naming "<scene file> (problem)").
knowledge::Task sceneTask(const Scene& scene, const knowledge::Domain& domain, const SceneProblemOptions& options = {},
                          std::string* problem_text = nullptr);

}  // namespace kvp
