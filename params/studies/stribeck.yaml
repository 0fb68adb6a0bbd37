# Stribeck (Bengisu–Akay, model B1) parameters: the rows of Table 7 (wear rates), Figure 8
# right (loci) and Figure 10 (damage after five million cycles).
# Askari & Andersen, Appl. Sci. 2021, §8.2.
# Run: knee_sim study params/studies/stribeck.yaml --out out/stribeck
title: "Stribeck friction parameters (paper Table 7, Figures 8 and 10)"
description: >
  Model B1 with the decay ξ, the peak speed v0 and the static/kinetic coefficients μ_s/μ_c
  of each row of Table 7, and a frictionless case (Figure 10a shows the frictionless
  joint). Wear by method iii (Abdelgaied), the method of Table 6; damage = wear × 5e6
  cycles + creep.
overrides:
  friction.model: B1
  wear.cycles: 5000000.0
# Steady: the femur trajectory changes < 50 µm RMS from one cycle to the next, after at
# least 3 cycles; max 6 is a cap: a case still changing after 6 cycles stops and is
# reported as not steady (marked † in the tables, values in italics).
cycles: {until_steady: 5.0e-5, min: 3, max: 6}
cases:
  - name: "0.2/0.13"
    set: {friction.xi: 10.0, friction.v0: 0.005, friction.mu_s: 0.2, friction.mu_c: 0.13}
  - name: "0.1/0.065"
    set: {friction.xi: 10.0, friction.v0: 0.005, friction.mu_s: 0.1, friction.mu_c: 0.065}
  - name: "0.05/0.0325"
    set: {friction.xi: 10.0, friction.v0: 0.005, friction.mu_s: 0.05, friction.mu_c: 0.0325}
  - name: "ξ = 5 s/m"
    set: {friction.xi: 5.0, friction.v0: 0.005, friction.mu_s: 0.1, friction.mu_c: 0.065}
  - name: "ξ = 15 s/m"
    set: {friction.xi: 15.0, friction.v0: 0.005, friction.mu_s: 0.1, friction.mu_c: 0.065}
  - name: "v0 = 2.5 mm/s"
    set: {friction.xi: 10.0, friction.v0: 0.0025, friction.mu_s: 0.1, friction.mu_c: 0.065}
  - name: "v0 = 10 mm/s"
    set: {friction.xi: 10.0, friction.v0: 0.01, friction.mu_s: 0.1, friction.mu_c: 0.065}
  - name: frictionless
    set: {friction.model: none}
tables:
  - kind: wear
    title: "Effect of the Stribeck parameters on wear rates, method iii (paper Table 7)"
    method: iii
    columns: [friction.xi, friction.v0, friction.mu_s, friction.mu_c]
    cases: ["0.2/0.13", "0.1/0.065", "0.05/0.0325", "ξ = 5 s/m", "ξ = 15 s/m", "v0 = 2.5 mm/s", "v0 = 10 mm/s"]
    # Source: Askari & Andersen 2021, Table 7 (seven rows (ξ [s/m], v0 [m/s], μs/μc);
    # linear wear medial and lateral in mm/Mc, volumetric wear in mm³/Mc), as printed.
    paper:
      source: "Askari & Andersen 2021, Table 7"
      rows:
        "0.2/0.13":      {medial: 0.059,  lateral: 0.03,  volumetric: 7.74}  # 10, 0.005, 0.2/0.13
        "0.1/0.065":     {medial: 0.0466, lateral: 0.044, volumetric: 6.81}  # 10, 0.005, 0.1/0.065
        "0.05/0.0325":   {medial: 0.04,   lateral: 0.046, volumetric: 7.3}   # 10, 0.005, 0.05/0.0325
        "ξ = 5 s/m":     {medial: 0.052,  lateral: 0.046, volumetric: 6.79}  # 5, 0.005, 0.1/0.065
        "ξ = 15 s/m":    {medial: 0.050,  lateral: 0.043, volumetric: 6.92}  # 15, 0.005, 0.1/0.065
        "v0 = 2.5 mm/s": {medial: 0.048,  lateral: 0.044, volumetric: 7.08}  # 10, 0.0025, 0.1/0.065
        "v0 = 10 mm/s":  {medial: 0.050,  lateral: 0.056, volumetric: 6.73}  # 10, 0.01, 0.1/0.065
  - kind: damage
    methods: [iii]
figures:
  - kind: loci
    title: "Femur-centre locus and rotations with the Stribeck coefficients (paper Figure 8, right)"
    cases: [frictionless, "0.05/0.0325", "0.1/0.065", "0.2/0.13"]
  - kind: wear_map
    title: "Damage after five million cycles (paper Figure 10)"
    quantity: damage
    method: iii
    unit: mm
    cases: [frictionless, "0.05/0.0325", "0.1/0.065", "0.2/0.13"]
