#pragma once
// A plan that searches as long as it is allowed to, for the tests that need
// one running (cancel, drain, 429, restart).

#include <string>

namespace kvp::test {

// A domain whose search runs as long as it is allowed to: a and b exclude
// each other, but the relaxation (and so the heuristic) does not know it,
// and every ordering of the switches is a new state.
inline const char* kSlowDomain = R"(domain slow
type switch
predicate on(switch)
predicate a()
predicate b()

action flip(?s:switch)
preconds:
  K(!on(?s))
effects:
  add(Kf, on(?s))

action setA()
preconds:
  K(!b()) & forallK(?s:switch) K(on(?s))
effects:
  add(Kf, a())

action setB()
preconds:
  K(!a()) & forallK(?s:switch) K(on(?s))
effects:
  add(Kf, b())

goal: K(a()) & K(b())
)";

inline std::string slowProblem() {
  std::string names, init;
  for (int i = 0; i < 22; ++i) {
    names += (i ? ", s" : "s") + std::to_string(i);
    init += "  K(!on(s" + std::to_string(i) + ")),\n";
  }
  return "problem p for slow\n\nobjects:\n  " + names + ": switch\n\ninit:\n" + init + "  K(!a()),\n  K(!b())\n";
}

}  // namespace kvp::test
