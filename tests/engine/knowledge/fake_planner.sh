#!/bin/sh
# A stand-in for Fast Downward in the external-planner tests:
#   fake_planner.sh domain.pddl problem.pddl --search MODE
# It checks that it was given the two files kvp exported, then acts by MODE:
#   good        writes a correct sas_plan for the two-rooms problem (upper case, like some planners print)
#   wrong       writes a plan whose second step is not applicable
#   anytime     writes sas_plan.1 and sas_plan.2 (the last is the one to use)
#   unsolvable  writes nothing and exits 11 (Fast Downward: search proved the task unsolvable)
#   slow        sleeps (the caller's timeout must kill it)
#   crash       exits 35 with a message
[ "$1" = domain.pddl ] && [ "$2" = problem.pddl ] || { echo "expected domain.pddl problem.pddl, got $1 $2" >&2; exit 36; }
grep -q "(define (domain" domain.pddl || { echo "domain.pddl is not a PDDL domain" >&2; exit 37; }
grep -q "(:init" problem.pddl || { echo "problem.pddl is not a PDDL problem" >&2; exit 38; }
[ "$3" = --search ] || { echo "expected --search MODE" >&2; exit 39; }
case "$4" in
  good)
    printf '(GO R1 A B)\n(go r1 b c)\n; cost = 2 (unit cost)\n' > sas_plan ;;
  wrong)
    printf '(go r1 a b)\n(go r1 a c)\n; cost = 2 (unit cost)\n' > sas_plan ;;
  anytime)
    printf '(go r1 a c)\n' > sas_plan.1
    printf '(go r1 a b)\n(go r1 b c)\n' > sas_plan.2 ;;
  unsolvable)
    exit 11 ;;
  slow)
    sleep 30 ;;
  *)
    echo "fake planner: unknown mode $4" >&2; exit 35 ;;
esac
exit 0
