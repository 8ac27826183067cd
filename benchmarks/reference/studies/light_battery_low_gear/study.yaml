# A design study: the paper's robot with a lighter, smaller battery and a lower gear reduction.
# Every key not written here is the paper's value (`hexapod-gym study init` writes them all, with sources).
# Run it:  hexapod-gym optimize --study examples/studies/light_battery_low_gear.yaml
name: light_battery_low_gear
description: "a 3000 mAh battery (0.3 kg lighter electronics box) and 100:1 reductors instead of 134:1"

constants:
  battery:
    # 14.8 V × 3000 mAh = 44.4 Wh (the paper's pack: 5000 mAh, 74 Wh); assumed for this study.
    stored_energy_j: 44.4 Wh
  masses:
    # The electronics and battery box, 0.3 kg lighter with the smaller pack (assumed; paper: 2.0 kg).
    electronics: 1700 g
  motor:
    # A lower reduction of the reductor (assumed; the paper's 26A class: 134:1): faster, weaker joints.
    gear_ratio: 100

# the paper's search space, scenario set and evaluation (absent sections are the paper's)
