# The quadruped's load: trunk mass x the legs' stage I gain, on the trot with the legs' parameters and the
# ground unknown (quadruped_stage12). 3 kg is the robot's; 5 kg makes the hind legs carry ~95 N, where the
# knee reaches its 15 N m limit in stance.
scenario: quadruped_stage12
duration_s: 8
seeds: [1]
grid:
  robot.trunk_mass_kg: [2.0, 3.0, 4.0, 5.0]   # kg
  controller.gamma_mass: [1.0, 2.0]           # kg s^2/m^2 (the paper's 2)
