description: "The quadruped walking: one leg in the air at a time, three on the belt (the exact scenario's legs)"
leg_scenario: exact
robot:
  gait: walk
  cycle_s: 3.2                      # s, D: four 0.8 s swings one after the other: a contact of 2.4 s
leg:
  coordinator:
    stage2_enabled: true            # -, D: a robot's legs always estimate their ground: in a hip's frame it moves with the trunk
