description: "The quadruped trotting on the belt, every leg's parameters and the ground known (the exact scenario's legs)"
leg_scenario: exact
robot:
  gait: trot
leg:
  coordinator:
    stage2_enabled: true            # -, D: a robot's legs always estimate their ground: in a hip's frame it moves with the trunk
