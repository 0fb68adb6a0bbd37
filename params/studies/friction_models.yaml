# The seven friction models of the paper's Table 1 with the three wear methods of Table 2:
# Table 5 (wear depth and volumetric wear), Figure 4 (wear maps), Figure 5 (loci),
# Figure 6 (phase portraits). Askari & Andersen, Appl. Sci. 2021, §8.1.
# Run: knee_sim study params/studies/friction_models.yaml --out out/friction_models
title: "Friction models × wear methods (paper Table 5, Figures 4–6)"
description: >
  Each friction model of Table 1 (A1–C1) drives the same gait; the steady cycle's wear is
  computed by the three methods of Table 2 (i Archard with k = 2.2e-16 m³/(N·m), ii Kang,
  iii Abdelgaied) and extrapolated linearly to a million cycles. The coefficients are those
  §8.1 states for Figure 5 (μ_s = 0.1, μ_c = 0.085, v0 = 1 mm/s, ξ = 10 s/m); the
  pressure-dependent models (A2, A3, B2, B3, C1) take μ_c from their own laws and B2/B3
  use μ_s = χ·μ_c with χ = 0.1/0.085.
overrides:
  friction.mu_s: 0.1
  friction.mu_c: 0.085
  friction.v0: 0.001               # m/s (1 mm/s)
  friction.xi: 10.0                # s/m
  friction.chi: 1.1764705882352942 # μ_s/μ_c = 0.1/0.085 for B2, B3
cycles: {until_steady: 5.0e-5, min: 3, max: 6}   # steady: the femur trajectory changes < 50 µm cycle to cycle
cases:
  - sweep:
      friction.model: [A1, A2, A3, B1, B2, B3, C1]
    name: "{friction.model}"
tables:
  - kind: wear_methods
    title: "Wear depth W.D. medial/lateral (mm/Mc) and volumetric wear V.W. (mm³/Mc) by method (paper Table 5)"
  - kind: damage
    methods: [i, iii]
figures:
  - kind: wear_map
    title: "Linear wear, method i (paper Figure 4)"
    quantity: wear
    method: i
    unit: mm_per_mc
    cases: [A1, A3, B1, C1]
  - kind: loci
    title: "Femur-centre locus and rotations (paper Figure 5)"
    cases: [A1, B1, B2, B3, C1]
  - kind: phase_portrait
    title: "Phase portraits (paper Figure 6)"
    cases: [A1, B1, C1]
