# Friction case A1 of Table 1, Askari & Andersen, "On the effect of friction on
# tibiofemoral joint kinematics", Appl. Sci. 2021 (the paper's default values).
# Modified Coulomb: μ = μ_c for |u_t| ≥ v0, μ_c·|u_t|/v0 below; μ_c constant.
# Use with any command: knee_sim friction --params-file params/friction/A1.yaml --plot A1.png
# Units SI: speeds in m/s, ξ in s/m, pressures in Pa (the empirical laws convert to MPa).
knee_sim:
  ros__parameters:
    friction:
      model: A1
      mu_c: 0.065     # kinetic coefficient [-] (the paper's μ_c of μ_s/μ_c = 0.1/0.065)
      v0: 0.005       # end of the ramp [m/s] (5 mm/s)
