# Friction case C1 of Table 1, Askari & Andersen, "On the effect of friction on
# tibiofemoral joint kinematics", Appl. Sci. 2021 (the paper's default values).
# Montes-Seguedo: μ = 0.54·σ_max^-0.58·SRR^-0.1·|v_m|^-0.1 (σ_max in MPa, v_m in mm/s), with model A's ramp below v0.
# Use with any command: knee_sim friction --params-file params/friction/C1.yaml --plot C1.png
# Units SI: speeds in m/s, ξ in s/m, pressures in Pa (the empirical laws convert to MPa).
# The paper gives no floors; these are knee_sim's (the law is singular as SRR, v_m → 0).
knee_sim:
  ros__parameters:
    friction:
      model: C1
      v0: 0.005       # end of the direction ramp [m/s] (5 mm/s)
      c1:
        srr_min: 0.1          # floor of |SRR| [-]
        v_m_min: 0.001        # floor of |v_m| [m/s] (1 mm/s)
        sigma_max_min: 1.0e6  # floor of σ_max [Pa] (1 MPa)
        mu_max: 0.25          # cap of μ [-] (the paper's cap on Wang's law)
