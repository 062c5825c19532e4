<?xml version="1.0"?>
<!--
  Open a safe, written in the original PKS XML format (untyped): reading the
  slip tells the agent the safe's combination (Kv), and dialling the code it
  knows to be the combination opens the safe.
  Exercises: the PKS front end (<pks> document with the problem inside the
  domain file, '^' conjunctions, ';' between effects) and Kv sensing.
  PKS XML is untyped, so the planner branches Kv(combination(safe1)) over
  every constant, safe1 included; dial takes ?c unchecked so that every
  branch (even "the combination is safe1") can be closed. A K(is_code(?c))
  precondition would leave that branch open and make the problem unsolvable.
-->
<pks>
  <domain name="safe-pks">
    <symbols>
      <predicates>
        open/1, is_safe/1, has_slip/1
      </predicates>
      <functions>
        combination/1
      </functions>
      <constants>
        c1, c2, c3
      </constants>
    </symbols>

    <actions>
      <action name="readCombination">
        <params>?s</params>
        <preconds>
          K(is_safe(?s)) ^ K(has_slip(?s)) ^ !Kv(combination(?s))
        </preconds>
        <effects>
          add(Kv, combination(?s));
        </effects>
      </action>

      <action name="dial">
        <params>?s, ?c</params>
        <preconds>
          K(is_safe(?s)) ^ K(combination(?s) = ?c) ^ K(!open(?s))
        </preconds>
        <effects>
          add(Kf, open(?s));
        </effects>
      </action>
    </actions>
  </domain>

  <problem name="open-safe1" domain="safe-pks">
    <objects>
      safe1
    </objects>
    <init>
      add(Kf, is_safe(safe1));
      add(Kf, has_slip(safe1));
      add(Kf, !open(safe1));
    </init>
    <goal>
      K(open(safe1))
    </goal>
  </problem>
</pks>
