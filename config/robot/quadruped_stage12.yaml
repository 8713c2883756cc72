description: "The quadruped trotting with each leg's parameters unknown and the ground believed 2 cm low: stages I and II per leg (section 4.2)"
leg_scenario: stage12
robot:
  gait: trot
