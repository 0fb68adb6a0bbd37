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
cycles: {until_steady: 5.0e-5, min: 3, max: 6}   # steady: the femur trajectory changes < 50 µm cycle to cycle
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
