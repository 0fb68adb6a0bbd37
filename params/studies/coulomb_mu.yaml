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
cycles: {until_steady: 5.0e-5, min: 3, max: 6}   # steady: the femur trajectory changes < 50 µm cycle to cycle
cases:
  - sweep:
      friction.mu_c: [0.2, 0.1, 0.05, 0.0]
    name: "μ_c = {friction.mu_c}"
tables:
  - kind: wear
    title: "Effect of the Coulomb coefficient on wear rates, method iii (paper Table 6)"
    method: iii
    columns: [friction.mu_c]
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
