# Friction-induced vibration: the spectrum of the femur acceleration (paper Figure 7) for
# Coulomb μ_c = 0.05, Stribeck μ_s/μ_c = 0.05/0.0325, and the models A1, B1, A2, C1; beyond the
# paper, the dynamic laws LuGre and Dahl against B1, B2, B3.
# Askari & Andersen, Appl. Sci. 2021, §8.1 (peaks near 12 kHz for μ ≥ 0.1, none at 0.05).
# Run: knee_sim study params/studies/vibration.yaml --out out/vibration
title: "Friction-induced vibration (paper Figure 7)"
description: >
  The amplitude spectrum of the femur-origin acceleration over the steady cycle (the three
  components combined), resampled uniformly at the rate of the median integrator step,
  Hann window. A1 and B1 use μ = 0.1 (the paper: "increasing the friction
  coefficient from 0.05 to 0.1, the joint vibrates"); A2 and C1 their pressure laws. The
  integrator's step bounds what the spectrum can show (nothing above 1/(2·step)): the
  maximum step is lowered to 20 µs so 12 kHz is resolved (the minimum step with it).
overrides:
  integrator.min_step: 1.0e-5      # s
  integrator.max_step: 2.0e-5      # s: Nyquist 25 kHz
cycles: 2                          # fixed: at a 20 µs step a cycle costs ~30× a normal one; the report
                                   # gives the trajectory change of the last cycle (not a steady test)
fft:
  signal: vector                   # root sum of squares of the components' spectra
  window: hann
  min_freq_hz: 100.0
  max_freq_hz: 20000.0
  peaks: 3
cases:
  - name: "(a) Coulomb μ_c = 0.05"
    set: {friction.model: A1, friction.mu_c: 0.05}
  - name: "(b) Stribeck 0.05/0.0325"
    set: {friction.model: B1, friction.mu_s: 0.05, friction.mu_c: 0.0325}
  - name: "(c) A1"
    set: {friction.model: A1, friction.mu_c: 0.1}
  - name: "(d) B1"
    set: {friction.model: B1, friction.mu_s: 0.1, friction.mu_c: 0.065}
  - name: "(e) A2"
    set: {friction.model: A2}
  - name: "(f) C1"
    set: {friction.model: C1}
  - name: "(g) LuGre 0.1/0.065"
    set: {friction.model: lugre, friction.mu_s: 0.1, friction.mu_c: 0.065}
  - name: "(h) Dahl 0.065"
    set: {friction.model: dahl, friction.mu_c: 0.065}
  # B2, B3: the Stribeck laws with pressure-dependent μ_c, at their defaults (the
  # comparison for the dynamic laws)
  - name: "(i) B2"
    set: {friction.model: B2}
  - name: "(j) B3"
    set: {friction.model: B3}
tables:
  - kind: vibration
    title: "Dominant frequencies of the femur acceleration"
figures:
  - kind: spectrum
    title: "FFT of the femur acceleration (paper Figure 7)"
    columns: 2
