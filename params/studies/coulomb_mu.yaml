# The Coulomb friction coefficient: Table 6 (wear rates, method iii), Figure 8 left
# (femur-centre loci) and Figure 9 (damage after five million cycles).
# Askari & Andersen, Appl. Sci. 2021, §8.2.
# Run: knee_sim study params/studies/coulomb_mu.yaml --out out/coulomb_mu
title: "Coulomb friction coefficient (paper Table 6, Figures 8–9)"
description: >
  The modified Coulomb law (model A1: μ = μ_c above v0 = 5 mm/s, a linear ramp below) with
  μ_c = 0.2, 0.1, 0.05 and 0 (frictionless). Wear by method iii (Abdelgaied), as in
  Table 6; damage = wear × 5e6 cycles + creep.
overrides:
  friction.model: A1
  friction.v0: 0.005               # m/s
  wear.cycles: 5000000.0
# Steady: the femur trajectory changes < 50 µm RMS from one cycle to the next, after at
# least 3 cycles; max 6 is a cap: a case still changing after 6 cycles stops and is
# reported as not steady (marked † in the tables, values in italics).
cycles: {until_steady: 5.0e-5, min: 3, max: 6}
cases:
  - sweep:
      friction.mu_c: [0.2, 0.1, 0.05, 0.0]
    name: "μ_c = {friction.mu_c}"
tables:
  - kind: wear
    title: "Effect of the Coulomb coefficient on wear rates, method iii (paper Table 6)"
    method: iii
    columns: [friction.mu_c]
    # Source: Askari & Andersen 2021, Table 6 (method iii; linear wear medial and
    # lateral in mm/Mc, volumetric wear in mm³/Mc). Its rows are μ_c = 0.2, 0.1, 0.05
    # and 0 (the text of the last row repeats the first three labels before "μ_c = 0").
    paper:
      source: "Askari & Andersen 2021, Table 6"
      rows:
        "μ_c = 0.2":  {medial: 0.031, lateral: 0.023, volumetric: 6.07}
        "μ_c = 0.1":  {medial: 0.060, lateral: 0.052, volumetric: 6.76}
        "μ_c = 0.05": {medial: 0.049, lateral: 0.050, volumetric: 7.01}
        "μ_c = 0.0":  {medial: 0.037, lateral: 0.031, volumetric: 6.09}
  - kind: damage
    methods: [iii]
figures:
  - kind: loci
    title: "Femur-centre locus and rotations with the Coulomb coefficient (paper Figure 8, left)"
  - kind: wear_map
    title: "Damage after five million cycles (paper Figure 9)"
    quantity: damage
    method: iii
    unit: mm
    cases: ["μ_c = 0.0", "μ_c = 0.05", "μ_c = 0.1", "μ_c = 0.2"]
