//! Friction at the tibiofemoral contact (paper §2–3, eq. 1–15, Table 1; docs/conventions.md §4).
//!
//! A friction law here is a **velocity law** (how μ depends on the sliding speed, eq. 1–11,
//! plus the dynamic LuGre and Dahl laws) × a **coefficient law** (where μ_c and μ_s come
//! from: constants, Wang's or Saikko's pressure laws, or Montes-Seguedo's empirical law).
//! [`Friction`] is that composition with its constants precomputed; the paper's seven
//! study cases (Table 1) are named presets of it:
//!
//! | model | velocity law | coefficient law |
//! |---|---|---|
//! | A1 | modified Coulomb ramp (eq. 4, k_sat = 1/v0) | constant μ_c |
//! | A2 | modified Coulomb ramp | Wang μ_c(σ) (eq. 12) |
//! | A3 | modified Coulomb ramp | Saikko μ_c(σ) (eq. 13) |
//! | B1 | Bengisu–Akay Stribeck (eq. 10) | constant μ_c, μ_s |
//! | B2 | Bengisu–Akay Stribeck | Wang μ_c(σ), μ_s = χ·μ_c |
//! | B3 | Bengisu–Akay Stribeck | Saikko μ_c(σ), μ_s = χ·μ_c |
//! | C1 | modified Coulomb ramp | Montes-Seguedo (eq. 14), floored and capped |
//!
//! The node traction on the femur is eq. 15 divided by the node's area,
//!
//! ```text
//! t = −μ(‖u_t‖, σ)·σ·u_t/‖u_t‖ − t_v(‖u_t‖)·u_t/‖u_t‖      [Pa]
//! ```
//!
//! with `u_t` the tangential slip velocity of the femoral point relative to the insert
//! [m/s] (eq. 18), σ the contact pressure [Pa] and t_v the viscous traction of the laws
//! that have one (eq. 5–7). The contact code multiplies by the node area dA (eq. 21).
//!
//! What each `friction.model` name means in the simulation:
//! - `A1` … `C1`: Table 1, as above.
//! - a velocity law's name (`coulomb`, `coulomb_stiction`, `tanh`, `linear_saturation`,
//!   `viscous`, `nonlinear_viscous`, `coulomb_viscous`, `stribeck`, `bengisu_akay`,
//!   `karnopp`, `lugre`, `dahl`): that law with constant `friction.mu_c`/`friction.mu_s`
//!   (so `linear_saturation` = A1, `bengisu_akay` = B1).
//! - a coefficient law's name (`wang`, `saikko`, `montes_seguedo`): that law with model
//!   A's ramp (= A2, A3, C1), because the paper only uses them with a velocity law that is
//!   continuous at zero sliding.
//! - `none`: frictionless.
//!
//! `friction.coefficient_law` replaces the model's coefficient law by another one (for
//! example `model: lugre` with `coefficient_law: wang`); its default `model` keeps it.
//!
//! Discontinuous laws (`coulomb`, `coulomb_stiction`, `coulomb_viscous`, `stribeck`,
//! `karnopp` at v_d) are implemented as the paper writes them: at exactly zero sliding
//! (or inside Karnopp's band) the friction balances the external tangential traction when
//! the caller knows it ([`FrictionContext::with_external_traction`]) and is zero when it
//! does not. The simulation does not know it per node and passes none, so these laws are
//! stiff there; prefer the smoothed ones for dynamics.

pub mod laws;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::params::{check, Section};

// =======================================================================================
// Parameters
// =======================================================================================

/// Name of the friction law used by the simulation (`friction.model`). See the module
/// docs for what each name means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ModelName {
    /// Table 1 A1: modified Coulomb (ramp below v0), constant μ_c.
    #[serde(rename = "A1")]
    A1,
    /// Table 1 A2: modified Coulomb with Wang's μ_c(σ).
    #[serde(rename = "A2")]
    A2,
    /// Table 1 A3: modified Coulomb with Saikko's μ_c(σ).
    #[serde(rename = "A3")]
    A3,
    /// Table 1 B1: Bengisu–Akay Stribeck, constant μ_c and μ_s.
    #[serde(rename = "B1")]
    B1,
    /// Table 1 B2: Bengisu–Akay Stribeck with Wang's μ_c(σ), μ_s = χ·μ_c. The default.
    #[default]
    #[serde(rename = "B2")]
    B2,
    /// Table 1 B3: Bengisu–Akay Stribeck with Saikko's μ_c(σ), μ_s = χ·μ_c.
    #[serde(rename = "B3")]
    B3,
    /// Table 1 C1: Montes-Seguedo's empirical μ with model A's ramp.
    #[serde(rename = "C1")]
    C1,
    /// Frictionless.
    None,
    /// Coulomb (eq. 1), constant μ_c.
    Coulomb,
    /// Coulomb with stiction (eq. 2), constant μ_c, μ_s.
    CoulombStiction,
    /// tanh-smoothed Coulomb (eq. 3), constant μ_c.
    Tanh,
    /// Linear saturation (eq. 4), constant μ_c (= A1).
    LinearSaturation,
    /// Linear viscous (eq. 5), k_v.
    Viscous,
    /// Nonlinear viscous (eq. 6), k_v, δ_v.
    NonlinearViscous,
    /// Coulomb + viscous (eq. 7), constant μ_c, k_v.
    CoulombViscous,
    /// Exponential Stribeck (eq. 8–9), constant μ_c, μ_s, v_q, δ_q.
    Stribeck,
    /// Bengisu–Akay Stribeck (eq. 10), constant μ_c, μ_s (= B1).
    BengisuAkay,
    /// Karnopp dead band (eq. 11) around Coulomb, constant μ_c, μ_s, v_d.
    Karnopp,
    /// Wang's μ_c(σ) with model A's ramp (= A2).
    Wang,
    /// Saikko's μ_c(σ) with model A's ramp (= A3).
    Saikko,
    /// Montes-Seguedo's μ with model A's ramp (= C1).
    MontesSeguedo,
    /// LuGre dynamic friction (bristle state per node), constant μ_c, μ_s.
    #[serde(rename = "lugre")]
    LuGre,
    /// Dahl dynamic friction (bristle state per node), constant μ_c.
    Dahl,
}

impl ModelName {
    /// Every name, in the order `--help` lists them.
    pub const ALL: [ModelName; 23] = [
        ModelName::A1,
        ModelName::A2,
        ModelName::A3,
        ModelName::B1,
        ModelName::B2,
        ModelName::B3,
        ModelName::C1,
        ModelName::None,
        ModelName::Coulomb,
        ModelName::CoulombStiction,
        ModelName::Tanh,
        ModelName::LinearSaturation,
        ModelName::Viscous,
        ModelName::NonlinearViscous,
        ModelName::CoulombViscous,
        ModelName::Stribeck,
        ModelName::BengisuAkay,
        ModelName::Karnopp,
        ModelName::Wang,
        ModelName::Saikko,
        ModelName::MontesSeguedo,
        ModelName::LuGre,
        ModelName::Dahl,
    ];

    /// The name as `friction.model` spells it.
    pub fn as_str(self) -> &'static str {
        match self {
            ModelName::A1 => "A1",
            ModelName::A2 => "A2",
            ModelName::A3 => "A3",
            ModelName::B1 => "B1",
            ModelName::B2 => "B2",
            ModelName::B3 => "B3",
            ModelName::C1 => "C1",
            ModelName::None => "none",
            ModelName::Coulomb => "coulomb",
            ModelName::CoulombStiction => "coulomb_stiction",
            ModelName::Tanh => "tanh",
            ModelName::LinearSaturation => "linear_saturation",
            ModelName::Viscous => "viscous",
            ModelName::NonlinearViscous => "nonlinear_viscous",
            ModelName::CoulombViscous => "coulomb_viscous",
            ModelName::Stribeck => "stribeck",
            ModelName::BengisuAkay => "bengisu_akay",
            ModelName::Karnopp => "karnopp",
            ModelName::Wang => "wang",
            ModelName::Saikko => "saikko",
            ModelName::MontesSeguedo => "montes_seguedo",
            ModelName::LuGre => "lugre",
            ModelName::Dahl => "dahl",
        }
    }

    /// The velocity law and coefficient law this name stands for.
    pub fn laws(self) -> (VelocityLaw, CoefficientLaw) {
        use CoefficientLaw as C;
        use VelocityLaw as V;
        match self {
            ModelName::A1 => (V::LinearSaturation, C::Constant),
            ModelName::A2 => (V::LinearSaturation, C::Wang),
            ModelName::A3 => (V::LinearSaturation, C::Saikko),
            ModelName::B1 => (V::BengisuAkay, C::Constant),
            ModelName::B2 => (V::BengisuAkay, C::Wang),
            ModelName::B3 => (V::BengisuAkay, C::Saikko),
            ModelName::C1 => (V::LinearSaturation, C::MontesSeguedo),
            ModelName::None => (V::Frictionless, C::Constant),
            ModelName::Coulomb => (V::Coulomb, C::Constant),
            ModelName::CoulombStiction => (V::CoulombStiction, C::Constant),
            ModelName::Tanh => (V::Tanh, C::Constant),
            ModelName::LinearSaturation => (V::LinearSaturation, C::Constant),
            ModelName::Viscous => (V::Viscous, C::Constant),
            ModelName::NonlinearViscous => (V::NonlinearViscous, C::Constant),
            ModelName::CoulombViscous => (V::CoulombViscous, C::Constant),
            ModelName::Stribeck => (V::Stribeck, C::Constant),
            ModelName::BengisuAkay => (V::BengisuAkay, C::Constant),
            ModelName::Karnopp => (V::Karnopp, C::Constant),
            ModelName::Wang => (V::LinearSaturation, C::Wang),
            ModelName::Saikko => (V::LinearSaturation, C::Saikko),
            ModelName::MontesSeguedo => (V::LinearSaturation, C::MontesSeguedo),
            ModelName::LuGre => (V::LuGre, C::Constant),
            ModelName::Dahl => (V::Dahl, C::Constant),
        }
    }
}

impl std::fmt::Display for ModelName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// `friction.coefficient_law`: where μ_c and μ_s come from, overriding the model's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CoefficientName {
    /// The coefficient law of `friction.model` (default).
    #[default]
    Model,
    /// Constant `friction.mu_c`, `friction.mu_s`.
    Constant,
    /// Wang's μ_c(σ) (eq. 12), μ_s = χ·μ_c.
    Wang,
    /// Saikko's μ_c(σ) (eq. 13), μ_s = χ·μ_c.
    Saikko,
    /// Montes-Seguedo's μ (eq. 14), μ_s = χ·μ.
    MontesSeguedo,
}

/// Floors and cap of Montes-Seguedo's law (model C1), which is singular as σ_max, SRR or
/// v_m → 0 (`friction.c1.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct C1Params {
    /// Floor of the sliding-to-rolling ratio |SRR| [-]. Default 0.1.
    pub srr_min: f64,
    /// Floor of the entrainment speed |v_m| [m/s]. Default 0.001 (1 mm/s).
    pub v_m_min: f64,
    /// Floor of the condyle's maximum pressure σ_max [Pa]. Default 1e6 (1 MPa).
    pub sigma_max_min: f64,
    /// Cap of μ [-]. Default 0.25, the cap the paper puts on Wang's law at low pressure.
    pub mu_max: f64,
}

impl Default for C1Params {
    fn default() -> Self {
        C1Params {
            srr_min: 0.1,
            v_m_min: 0.001,
            sigma_max_min: 1e6,
            mu_max: 0.25,
        }
    }
}

/// LuGre bristle parameters (`friction.lugre.*`), per unit normal pressure so that the
/// law scales with the local σ (see [`VelocityLaw::LuGre`]). Illustrative defaults, not
/// fitted to UHMWPE data (the paper has none).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LuGreParams {
    /// Bristle stiffness per unit pressure σ0 [1/m]: traction σ·σ0·z per deflection z.
    /// Default 1e4 (pre-sliding deflection μ_s/σ0 = 10 µm).
    pub sigma0: f64,
    /// Bristle damping per unit pressure σ1 [s/m]: traction σ·σ1·ż. Default 0.1.
    pub sigma1: f64,
    /// Viscous traction coefficient σ2 [Pa·s/m] (not scaled by σ). Default 0.
    pub sigma2: f64,
}

impl Default for LuGreParams {
    fn default() -> Self {
        LuGreParams {
            sigma0: 1e4,
            sigma1: 0.1,
            sigma2: 0.0,
        }
    }
}

/// Dahl bristle parameters (`friction.dahl.*`), per unit normal pressure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DahlParams {
    /// Rest stiffness per unit pressure σ0 [1/m]: traction σ·σ0·z. Default 1e4
    /// (pre-sliding deflection μ_c/σ0 = 6.5 µm).
    pub sigma0: f64,
}

impl Default for DahlParams {
    fn default() -> Self {
        DahlParams { sigma0: 1e4 }
    }
}

/// Friction parameters (`friction.*`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrictionParams {
    /// Friction law: A1 A2 A3 B1 B2 B3 C1, none, or a law's name (module docs).
    /// Default `B2`.
    pub model: ModelName,
    /// Coefficient law overriding the model's: model, constant, wang, saikko,
    /// montes_seguedo. Default `model`.
    pub coefficient_law: CoefficientName,
    /// Kinetic (Coulomb) coefficient μ_c [-] of the constant coefficient law. Default 0.065.
    pub mu_c: f64,
    /// Static (peak) coefficient μ_s [-] of the constant coefficient law. Default 0.1.
    pub mu_s: f64,
    /// Velocity scale v0 [m/s]: end of model A's ramp, Bengisu–Akay peak, tanh scale
    /// (k = 1/v0), linear saturation (k_sat = 1/v0). Default 0.005.
    pub v0: f64,
    /// Bengisu–Akay decay ξ [s/m]. Default 10.
    pub xi: f64,
    /// μ_s/μ_c for pressure-dependent coefficient laws (B2, B3) [-], ≥ 1.
    /// Default 0.1/0.065 ≈ 1.538.
    pub chi: f64,
    /// Viscous coefficient k_v [Pa·s/m] (eq. 5, 7; Pa·(s/m)^δ_v for eq. 6): traction, not
    /// scaled by σ. Default 1e5 (a 0.01 Pa·s film 0.1 µm thick).
    pub k_v: f64,
    /// Exponent δ_v of nonlinear viscous friction (eq. 6) [-]. Default 1.
    pub delta_v: f64,
    /// Stribeck velocity v_q [m/s] of eq. 9 (and of LuGre's steady state). Default 0.005.
    pub v_q: f64,
    /// Stribeck exponent δ_q of eq. 9 [-]. Default 2.
    pub delta_q: f64,
    /// Karnopp dead band v_d [m/s] (eq. 11). Default 1e-4.
    pub v_d: f64,
    /// Montes-Seguedo (C1) floors and cap.
    pub c1: C1Params,
    /// LuGre bristle parameters.
    pub lugre: LuGreParams,
    /// Dahl bristle parameters.
    pub dahl: DahlParams,
}

impl Default for FrictionParams {
    fn default() -> Self {
        FrictionParams {
            model: ModelName::B2,
            coefficient_law: CoefficientName::Model,
            mu_c: 0.065,
            mu_s: 0.1,
            v0: 0.005,
            xi: 10.0,
            chi: 0.1 / 0.065,
            k_v: 1e5,
            delta_v: 1.0,
            v_q: 0.005,
            delta_q: 2.0,
            v_d: 1e-4,
            c1: C1Params::default(),
            lugre: LuGreParams::default(),
            dahl: DahlParams::default(),
        }
    }
}

impl FrictionParams {
    /// The velocity law and coefficient law these parameters select.
    pub fn laws(&self) -> (VelocityLaw, CoefficientLaw) {
        let (v, c) = self.model.laws();
        let c = match self.coefficient_law {
            CoefficientName::Model => c,
            CoefficientName::Constant => CoefficientLaw::Constant,
            CoefficientName::Wang => CoefficientLaw::Wang,
            CoefficientName::Saikko => CoefficientLaw::Saikko,
            CoefficientName::MontesSeguedo => CoefficientLaw::MontesSeguedo,
        };
        (v, c)
    }
}

impl Section for FrictionParams {
    fn validate(&self, p: &str) -> Result<()> {
        let k = |f: &str| check::key(p, f);
        check::in_range(&k("mu_c"), self.mu_c, 0.0, 2.0)?;
        check::in_range(&k("mu_s"), self.mu_s, 0.0, 2.0)?;
        check::in_range(&k("v0"), self.v0, 1e-9, 10.0)?;
        check::in_range(&k("xi"), self.xi, 0.0, 1e6)?;
        check::in_range(&k("chi"), self.chi, 1.0, 100.0)?;
        check::in_range(&k("k_v"), self.k_v, 0.0, 1e12)?;
        check::in_range(&k("delta_v"), self.delta_v, 0.01, 10.0)?;
        check::in_range(&k("v_q"), self.v_q, 1e-9, 10.0)?;
        check::in_range(&k("delta_q"), self.delta_q, 0.01, 10.0)?;
        check::in_range(&k("v_d"), self.v_d, 1e-12, 10.0)?;
        check::in_range(&k("c1.srr_min"), self.c1.srr_min, 1e-9, 10.0)?;
        check::in_range(&k("c1.v_m_min"), self.c1.v_m_min, 1e-9, 10.0)?;
        check::in_range(&k("c1.sigma_max_min"), self.c1.sigma_max_min, 1.0, 1e10)?;
        check::in_range(&k("c1.mu_max"), self.c1.mu_max, 1e-6, 2.0)?;
        check::in_range(&k("lugre.sigma0"), self.lugre.sigma0, 1e-6, 1e12)?;
        check::in_range(&k("lugre.sigma1"), self.lugre.sigma1, 0.0, 1e6)?;
        check::in_range(&k("lugre.sigma2"), self.lugre.sigma2, 0.0, 1e12)?;
        check::in_range(&k("dahl.sigma0"), self.dahl.sigma0, 1e-6, 1e12)?;
        // The bristle laws divide by the steady-state coefficient.
        let (v, c) = self.laws();
        if c == CoefficientLaw::Constant {
            let needs_c = matches!(v, VelocityLaw::LuGre | VelocityLaw::Dahl);
            let needs_s = v == VelocityLaw::LuGre;
            let model = self.model.as_str();
            if needs_c && self.mu_c <= 0.0 {
                return Err(Error::param(
                    k("mu_c"),
                    format!("must be greater than 0 for model `{model}` (its bristle law divides by it)"),
                ));
            }
            if needs_s && self.mu_s <= 0.0 {
                return Err(Error::param(
                    k("mu_s"),
                    format!("must be greater than 0 for model `{model}` (its bristle law divides by it)"),
                ));
            }
        }
        Ok(())
    }
}

// =======================================================================================
// The composed law
// =======================================================================================

/// How μ depends on the sliding speed s = ‖u_t‖ [m/s]. μ_c, μ_s come from the
/// [`CoefficientLaw`]; v0, ξ, k_v, … from [`FrictionParams`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum VelocityLaw {
    /// No friction: t = 0.
    Frictionless,
    /// Coulomb (eq. 1): μ = μ_c for s > 0. Discontinuous: at s = 0 the friction balances
    /// the external tangential traction up to μ_c·σ (zero when it is unknown).
    Coulomb,
    /// Coulomb with stiction (eq. 2): μ = μ_c for s > 0; at s = 0 it balances the external
    /// traction up to μ_s·σ (zero when unknown).
    CoulombStiction,
    /// tanh-smoothed Coulomb (eq. 3): μ = μ_c·tanh(s/v0) (k = 1/v0). Zero at s = 0.
    Tanh,
    /// Linear saturation (eq. 4) = Table 1 model A's ramp: μ = μ_c·min(s/v0, 1)
    /// (k_sat = 1/v0). Zero at s = 0.
    LinearSaturation,
    /// Linear viscous (eq. 5): t = −k_v·u_t [Pa], k_v in Pa·s/m; no σ-proportional part.
    Viscous,
    /// Nonlinear viscous (eq. 6): ‖t‖ = k_v·s^δ_v [Pa], k_v in Pa·(s/m)^δ_v.
    NonlinearViscous,
    /// Coulomb + viscous (eq. 7): t = −μ_c·σ·û − k_v·u_t for s > 0; stiction as Coulomb
    /// at s = 0.
    CoulombViscous,
    /// Exponential Stribeck (eq. 8–9): μ = μ_c + (μ_s − μ_c)·exp(−(s/v_q)^δ_q) for s > 0;
    /// at s = 0 it balances the external traction up to μ_s·σ (zero when unknown).
    Stribeck,
    /// Bengisu–Akay Stribeck (eq. 10, docs/conventions.md §4): μ = μ_s·(1 − (s − v0)²/v0²) below v0,
    /// μ_c + (μ_s − μ_c)·exp(−ξ(s − v0)) at and above. Zero at s = 0, peak μ_s at v0.
    BengisuAkay,
    /// Karnopp (eq. 11): for s < v_d the node sticks, and the friction balances the
    /// external tangential traction up to μ_s·σ; for s ≥ v_d, Coulomb μ_c.
    ///
    /// The simulation does not know the external traction per node and passes none; the
    /// law then stands in for the sticking force with a stiff linear ramp μ = μ_s·s/v_d
    /// inside the band (the traction that stops the node within the band, bounded by the
    /// static limit), dropping to μ_c at v_d.
    Karnopp,
    /// LuGre dynamic friction, per node, with bristle deflection z [m] (tangential):
    ///
    /// ```text
    /// g(s) = μ_c + (μ_s − μ_c)·exp(−(s/v_q)^δ_q)        (eq. 9)
    /// ż    = u_t − σ0·s·z/g(s)                          [m/s]
    /// t    = −σ·(σ0·z + σ1·ż) − σ2·u_t                  [Pa]
    /// ```
    ///
    /// σ0 [1/m] and σ1 [s/m] are per unit pressure, so the bristles' stiffness and damping
    /// scale with the local σ (Amontons); σ2 [Pa·s/m] is a viscous traction. Steady state
    /// (ż = 0): z = g(s)·û/σ0 and t = −g(s)·σ·û − σ2·u_t, the Stribeck curve.
    LuGre,
    /// Dahl dynamic friction (exponent 1), per node, bristle deflection z [m]:
    ///
    /// ```text
    /// ż = u_t − σ0·s·z/μ_c           [m/s]
    /// t = −σ·σ0·z                    [Pa]
    /// ```
    ///
    /// σ0 [1/m] per unit pressure. Steady state: z = μ_c·û/σ0, t = −μ_c·σ·û (Coulomb).
    Dahl,
}

impl VelocityLaw {
    /// snake_case name.
    pub fn as_str(self) -> &'static str {
        match self {
            VelocityLaw::Frictionless => "none",
            VelocityLaw::Coulomb => "coulomb",
            VelocityLaw::CoulombStiction => "coulomb_stiction",
            VelocityLaw::Tanh => "tanh",
            VelocityLaw::LinearSaturation => "linear_saturation",
            VelocityLaw::Viscous => "viscous",
            VelocityLaw::NonlinearViscous => "nonlinear_viscous",
            VelocityLaw::CoulombViscous => "coulomb_viscous",
            VelocityLaw::Stribeck => "stribeck",
            VelocityLaw::BengisuAkay => "bengisu_akay",
            VelocityLaw::Karnopp => "karnopp",
            VelocityLaw::LuGre => "lugre",
            VelocityLaw::Dahl => "dahl",
        }
    }

    /// True for the laws with an internal bristle state per node (LuGre, Dahl).
    pub fn is_dynamic(self) -> bool {
        matches!(self, VelocityLaw::LuGre | VelocityLaw::Dahl)
    }
}

/// Where μ_c and μ_s come from. Pressure σ in Pa, converted to MPa inside the law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CoefficientLaw {
    /// μ_c = `friction.mu_c`, μ_s = `friction.mu_s`.
    Constant,
    /// μ_c = [`laws::wang`]`(σ)`, μ_s = χ·μ_c.
    Wang,
    /// μ_c = [`laws::saikko`]`(σ)`, μ_s = χ·μ_c.
    Saikko,
    /// μ_c = [`laws::montes_seguedo_limited`]`(σ_max, SRR, v_m)` from the
    /// [`FrictionContext`] (independent of the node's own σ), μ_s = χ·μ_c.
    MontesSeguedo,
}

impl CoefficientLaw {
    /// snake_case name.
    pub fn as_str(self) -> &'static str {
        match self {
            CoefficientLaw::Constant => "constant",
            CoefficientLaw::Wang => "wang",
            CoefficientLaw::Saikko => "saikko",
            CoefficientLaw::MontesSeguedo => "montes_seguedo",
        }
    }
}

/// What a node's friction depends on besides its own slip and pressure. Small and `Copy`:
/// build one per condyle per evaluation with [`Friction::context`] (which precomputes
/// Montes-Seguedo's coefficient), and add a node's external traction with
/// [`FrictionContext::with_external_traction`] when known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionContext {
    max_pressure: f64,
    srr: f64,
    entrainment_speed: f64,
    external_traction: Option<Vector3<f64>>,
    /// Montes-Seguedo μ precomputed by [`Friction::context`]; NaN = compute on demand.
    c1_mu: f64,
}

impl Default for FrictionContext {
    /// σ_max = 0, SRR = 1, v_m = 0, no external traction (the C1 floors then apply).
    fn default() -> Self {
        FrictionContext::new(0.0, 1.0, 0.0)
    }
}

impl FrictionContext {
    /// A context: `max_pressure` σ_max of the node's condyle [Pa], `srr` the
    /// sliding-to-rolling ratio [-], `entrainment_speed` v_m [m/s] (used by C1 only).
    /// Prefer [`Friction::context`], which also precomputes C1's coefficient.
    pub fn new(max_pressure: f64, srr: f64, entrainment_speed: f64) -> Self {
        FrictionContext {
            max_pressure,
            srr,
            entrainment_speed,
            external_traction: None,
            c1_mu: f64::NAN,
        }
    }

    /// The same context with the node's external tangential traction `t_e` [Pa]: the
    /// tangential traction all other forces exert on the femur at the node, which the
    /// sticking laws (Coulomb at s = 0, Karnopp's band, eq. 1, 2, 8, 11) balance:
    /// t = −t_e, limited to the static bound.
    pub fn with_external_traction(mut self, t_e: Vector3<f64>) -> Self {
        self.external_traction = Some(t_e);
        self
    }

    /// σ_max [Pa].
    pub fn max_pressure(&self) -> f64 {
        self.max_pressure
    }
    /// SRR [-].
    pub fn srr(&self) -> f64 {
        self.srr
    }
    /// v_m [m/s].
    pub fn entrainment_speed(&self) -> f64 {
        self.entrainment_speed
    }
    /// External tangential traction [Pa], if known.
    pub fn external_traction(&self) -> Option<Vector3<f64>> {
        self.external_traction
    }
}

/// Precomputed constants of a [`Friction`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Consts {
    mu_c: f64,
    mu_s: f64,
    chi: f64,
    v0: f64,
    inv_v0: f64,
    xi: f64,
    k_v: f64,
    delta_v: f64,
    v_q: f64,
    delta_q: f64,
    v_d: f64,
    inv_v_d: f64,
    c1: [f64; 4], // sigma_max_min, srr_min, v_m_min, mu_max
    lg_sigma0: f64,
    lg_sigma1: f64,
    lg_sigma2: f64,
    dahl_sigma0: f64,
}

/// Result of evaluating the law at one speed and pressure.
#[derive(Debug, Clone, Copy)]
enum Eval {
    /// Sliding: traction magnitude μ·σ + viscous [Pa], against u_t.
    Slide { mu: f64, viscous: f64 },
    /// Sticking: the friction balances the external traction up to `limit`·σ.
    Stick { limit: f64 },
}

/// A friction law: a [`VelocityLaw`] × a [`CoefficientLaw`] with its constants.
/// Cheap to copy; evaluation allocates nothing and dispatches on two enums.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    velocity: VelocityLaw,
    coefficient: CoefficientLaw,
    k: Consts,
}

impl Friction {
    /// The law `params` select (`friction.model`, `friction.coefficient_law`), with its
    /// constants. Validates the parameters (the error names the key).
    pub fn from_params(params: &FrictionParams) -> Result<Friction> {
        params.validate("friction")?;
        let (velocity, coefficient) = params.laws();
        Ok(Friction::compose(velocity, coefficient, params))
    }

    /// Any velocity law × any coefficient law, constants from `params` (not validated:
    /// call [`Section::validate`] on user input first).
    pub fn compose(
        velocity: VelocityLaw,
        coefficient: CoefficientLaw,
        params: &FrictionParams,
    ) -> Friction {
        let p = params;
        Friction {
            velocity,
            coefficient,
            k: Consts {
                mu_c: p.mu_c,
                mu_s: p.mu_s,
                chi: p.chi,
                v0: p.v0,
                inv_v0: 1.0 / p.v0,
                xi: p.xi,
                k_v: p.k_v,
                delta_v: p.delta_v,
                v_q: p.v_q,
                delta_q: p.delta_q,
                v_d: p.v_d,
                inv_v_d: 1.0 / p.v_d,
                c1: [p.c1.sigma_max_min, p.c1.srr_min, p.c1.v_m_min, p.c1.mu_max],
                lg_sigma0: p.lugre.sigma0,
                lg_sigma1: p.lugre.sigma1,
                lg_sigma2: p.lugre.sigma2,
                dahl_sigma0: p.dahl.sigma0,
            },
        }
    }

    /// The velocity law.
    pub fn velocity_law(&self) -> VelocityLaw {
        self.velocity
    }

    /// The coefficient law.
    pub fn coefficient_law(&self) -> CoefficientLaw {
        self.coefficient
    }

    /// True when the law has a bristle state per node: use [`Friction::bristle`].
    pub fn is_dynamic(&self) -> bool {
        self.velocity.is_dynamic()
    }

    /// A context for one condyle (σ_max [Pa], SRR [-], v_m [m/s]) with C1's coefficient
    /// precomputed, so that per-node evaluation costs no powers. A context made by one
    /// `Friction` should be used with that `Friction` only.
    pub fn context(&self, max_pressure: f64, srr: f64, entrainment_speed: f64) -> FrictionContext {
        let mut c = FrictionContext::new(max_pressure, srr, entrainment_speed);
        if self.coefficient == CoefficientLaw::MontesSeguedo {
            c.c1_mu = self.montes_seguedo(&c);
        }
        c
    }

    #[inline]
    fn montes_seguedo(&self, ctx: &FrictionContext) -> f64 {
        let [smin, rmin, vmin, mumax] = self.k.c1;
        laws::montes_seguedo_limited(
            ctx.max_pressure,
            ctx.srr,
            ctx.entrainment_speed,
            smin,
            rmin,
            vmin,
            mumax,
        )
    }

    /// (μ_c, μ_s) at pressure σ [Pa].
    // Always inlined: it runs once per contact node and evaluation (see the release
    // profile of knee_core in the workspace's Cargo.toml).
    #[inline(always)]
    fn coefficients(&self, pressure: f64, ctx: &FrictionContext) -> (f64, f64) {
        let k = &self.k;
        let c = match self.coefficient {
            CoefficientLaw::Constant => return (k.mu_c, k.mu_s),
            CoefficientLaw::Wang => laws::wang(pressure),
            CoefficientLaw::Saikko => laws::saikko(pressure),
            CoefficientLaw::MontesSeguedo => {
                if ctx.c1_mu.is_nan() {
                    self.montes_seguedo(ctx)
                } else {
                    ctx.c1_mu
                }
            }
        };
        (c, k.chi * c)
    }

    /// μ_c and μ_s of the coefficient law at pressure σ [Pa] (for reports and plots).
    pub fn coefficients_at(&self, pressure: f64, ctx: &FrictionContext) -> (f64, f64) {
        self.coefficients(pressure, ctx)
    }

    /// The law at speed s ≥ 0 [m/s] and pressure σ [Pa] (steady state for LuGre/Dahl).
    // Always inlined: it runs once per contact node and evaluation (see the release
    // profile of knee_core in the workspace's Cargo.toml).
    #[inline(always)]
    fn eval(&self, s: f64, pressure: f64, ctx: &FrictionContext) -> Eval {
        use VelocityLaw as V;
        let k = &self.k;
        if self.velocity == V::Frictionless {
            return Eval::Slide {
                mu: 0.0,
                viscous: 0.0,
            };
        }
        let (mu_c, mu_s) = self.coefficients(pressure, ctx);
        let slide = |mu: f64| Eval::Slide { mu, viscous: 0.0 };
        match self.velocity {
            V::Frictionless => slide(0.0),
            V::Coulomb => {
                if s == 0.0 {
                    Eval::Stick { limit: mu_c }
                } else {
                    slide(mu_c)
                }
            }
            V::CoulombStiction => {
                if s == 0.0 {
                    Eval::Stick { limit: mu_s }
                } else {
                    slide(mu_c)
                }
            }
            V::Tanh => slide(mu_c * (s * k.inv_v0).tanh()),
            V::LinearSaturation => slide(mu_c * (s * k.inv_v0).min(1.0)),
            V::Viscous => Eval::Slide {
                mu: 0.0,
                viscous: k.k_v * s,
            },
            V::NonlinearViscous => Eval::Slide {
                mu: 0.0,
                viscous: laws::viscous(s, k.k_v, k.delta_v),
            },
            V::CoulombViscous => {
                if s == 0.0 {
                    Eval::Stick { limit: mu_c }
                } else {
                    Eval::Slide {
                        mu: mu_c,
                        viscous: k.k_v * s,
                    }
                }
            }
            V::Stribeck => {
                if s == 0.0 {
                    Eval::Stick { limit: mu_s }
                } else {
                    slide(laws::stribeck(s, mu_c, mu_s, k.v_q, k.delta_q))
                }
            }
            V::BengisuAkay => slide(laws::bengisu_akay(s, mu_c, mu_s, k.v0, k.xi)),
            V::Karnopp => {
                if s < k.v_d {
                    if ctx.external_traction.is_some() {
                        Eval::Stick { limit: mu_s }
                    } else {
                        slide(mu_s * s * k.inv_v_d)
                    }
                } else {
                    slide(mu_c)
                }
            }
            V::LuGre => Eval::Slide {
                mu: laws::stribeck(s, mu_c, mu_s, k.v_q, k.delta_q),
                viscous: k.lg_sigma2 * s,
            },
            V::Dahl => slide(mu_c),
        }
    }

    /// Friction traction on the femur at one contact node (eq. 15 per unit area) [Pa]:
    /// `t = −(μ(‖u_t‖, σ)·σ + t_v)·u_t/‖u_t‖`, opposing the slip velocity `u_t` [m/s].
    ///
    /// `pressure` σ [Pa]: no contact (σ ≤ 0) gives zero. Zero slip gives zero for the
    /// smoothed laws, and the sticking traction (−t_e, bounded) for the sticking laws when
    /// `ctx` carries the external traction t_e. NaN inputs give NaN (so the integrator
    /// sees them). For LuGre/Dahl this is their steady state (ż = 0); the simulation uses
    /// [`Friction::bristle`].
    // Always inlined: it runs once per contact node and evaluation (see the release
    // profile of knee_core in the workspace's Cargo.toml).
    #[inline(always)]
    pub fn traction(
        &self,
        u_t: &Vector3<f64>,
        pressure: f64,
        ctx: &FrictionContext,
    ) -> Vector3<f64> {
        if pressure <= 0.0 {
            return Vector3::zeros();
        }
        let s = u_t.norm();
        resolve(u_t, pressure, s, self.eval(s, pressure, ctx), ctx)
    }

    /// [`Friction::traction`] at every node of `nodes`, each node's slip velocity and
    /// pressure read by `slip` and its traction handed to `set`: the same values, bit
    /// for bit, as a call per node.
    ///
    /// Node by node, the traction is one long chain of dependent operations (the slip
    /// speed's square root, the coefficient law, the speed law's exponential, the
    /// division by the speed) that leaves the CPU waiting. Here it is taken in three
    /// passes over the nodes, each of short independent iterations that the CPU
    /// overlaps: the speeds, the law at each node, the tractions. `work` keeps the
    /// per-node values between the passes (reused, so nothing is allocated once it has
    /// grown). LuGre and Dahl have no per-node static traction to batch: their
    /// simulation advances each node's bristle (see `crate::sim`).
    #[inline(always)]
    pub fn tractions<N>(
        &self,
        nodes: &mut [N],
        slip: impl Fn(&N) -> (Vector3<f64>, f64),
        mut set: impl FnMut(&mut N, Vector3<f64>),
        ctx: &FrictionContext,
        work: &mut TractionWork,
    ) {
        let TractionWork { speed, law } = work;
        speed.clear();
        law.clear();
        speed.reserve(nodes.len());
        law.reserve(nodes.len());
        // plain loops (not `extend`, which is not inlined): the passes then take the
        // caller's target features (the contact pass's AVX2 build)
        for n in nodes.iter() {
            speed.push(slip(n).0.norm());
        }
        for (n, &s) in nodes.iter().zip(speed.iter()) {
            let p = slip(n).1;
            // out of contact (σ ≤ 0) the law is not evaluated; the third pass gives
            // such a node no traction whatever this placeholder says
            law.push(if p <= 0.0 {
                Eval::Stick { limit: 0.0 }
            } else {
                self.eval(s, p, ctx)
            });
        }
        for ((n, &s), &e) in nodes.iter_mut().zip(speed.iter()).zip(law.iter()) {
            let (u, p) = slip(n);
            let t = if p <= 0.0 {
                Vector3::zeros()
            } else {
                resolve(&u, p, s, e, ctx)
            };
            set(n, t);
        }
    }

    /// The friction coefficient at speed `speed` [m/s] (its magnitude is used) and pressure
    /// σ [Pa]: ‖t‖/σ, the ratio a tribometer measures. It includes the viscous part
    /// (t_v/σ) when σ > 0; at σ = 0 it is the σ-proportional part alone (its limit). For
    /// a sticking law at zero speed it is ‖t_e‖/σ bounded by the static limit, 0 when
    /// t_e is unknown. LuGre/Dahl: steady state.
    pub fn mu(&self, speed: f64, pressure: f64, ctx: &FrictionContext) -> f64 {
        let s = speed.abs();
        let pressure = pressure.max(0.0);
        match self.eval(s, pressure, ctx) {
            Eval::Slide { mu, viscous } => {
                if pressure > 0.0 {
                    mu + viscous / pressure
                } else {
                    mu
                }
            }
            Eval::Stick { limit } => match ctx.external_traction {
                Some(t) if pressure > 0.0 => t.norm().min(limit * pressure) / pressure,
                _ => 0.0,
            },
        }
    }

    /// Dynamic laws (LuGre, Dahl): the bristle deflection's rate ż [m/s] and the traction
    /// on the femur t [Pa] at one node, from the deflection `z` [m] (the node's state,
    /// tangential), the slip velocity `u_t` [m/s] and the pressure σ [Pa]. Formulas in
    /// [`VelocityLaw::LuGre`] and [`VelocityLaw::Dahl`].
    ///
    /// Out of contact (σ ≤ 0) both are zero; the contact code should reset z to zero when
    /// a node leaves contact (its junctions break) and may project z on the tangent plane.
    /// Laws without a state return ż = 0 and [`Friction::traction`].
    #[inline]
    pub fn bristle(
        &self,
        z: &Vector3<f64>,
        u_t: &Vector3<f64>,
        pressure: f64,
        ctx: &FrictionContext,
    ) -> (Vector3<f64>, Vector3<f64>) {
        if !self.is_dynamic() {
            return (Vector3::zeros(), self.traction(u_t, pressure, ctx));
        }
        if pressure <= 0.0 {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let zdot = self.bristle_rate(z, u_t, pressure, ctx);
        (zdot, self.bristle_traction(z, &zdot, u_t, pressure))
    }

    /// ż [m/s] of the dynamic laws (zero for the others and out of contact).
    #[inline]
    pub fn bristle_rate(
        &self,
        z: &Vector3<f64>,
        u_t: &Vector3<f64>,
        pressure: f64,
        ctx: &FrictionContext,
    ) -> Vector3<f64> {
        if pressure <= 0.0 || !self.is_dynamic() {
            return Vector3::zeros();
        }
        u_t - z * self.bristle_relaxation(u_t, pressure, ctx)
    }

    /// The dynamic laws' ż = u_t − a·z is linear in z: its rate a [1/s] (σ0·‖u_t‖/g(‖u_t‖)
    /// for LuGre, σ0·‖u_t‖/μ_c for Dahl; zero for the other laws and out of contact). With
    /// u_t held, `z(t) = u_t/a + (z₀ − u_t/a)·e^(−a·t)`: [`bristle_advance`].
    #[inline]
    pub fn bristle_relaxation(
        &self,
        u_t: &Vector3<f64>,
        pressure: f64,
        ctx: &FrictionContext,
    ) -> f64 {
        if pressure <= 0.0 {
            return 0.0;
        }
        let k = &self.k;
        let s = u_t.norm();
        match self.velocity {
            VelocityLaw::LuGre => {
                let (mu_c, mu_s) = self.coefficients(pressure, ctx);
                let g = laws::stribeck(s, mu_c, mu_s, k.v_q, k.delta_q);
                k.lg_sigma0 * s / g
            }
            VelocityLaw::Dahl => {
                let (mu_c, _) = self.coefficients(pressure, ctx);
                k.dahl_sigma0 * s / mu_c
            }
            _ => 0.0,
        }
    }

    /// Traction [Pa] of the dynamic laws from (z, ż, u_t, σ); [`Friction::traction`]'s
    /// formula is not used here. Zero for the static laws (use [`Friction::traction`]).
    #[inline]
    pub fn bristle_traction(
        &self,
        z: &Vector3<f64>,
        zdot: &Vector3<f64>,
        u_t: &Vector3<f64>,
        pressure: f64,
    ) -> Vector3<f64> {
        if pressure <= 0.0 {
            return Vector3::zeros();
        }
        let k = &self.k;
        match self.velocity {
            VelocityLaw::LuGre => {
                -(z * k.lg_sigma0 + zdot * k.lg_sigma1) * pressure - u_t * k.lg_sigma2
            }
            VelocityLaw::Dahl => -z * (k.dahl_sigma0 * pressure),
            _ => Vector3::zeros(),
        }
    }
}

/// The traction [Pa] at slip `u_t`, pressure σ > 0 and slip speed `s = ‖u_t‖` of the
/// law's evaluation `e` there.
#[inline(always)]
fn resolve(
    u_t: &Vector3<f64>,
    pressure: f64,
    s: f64,
    e: Eval,
    ctx: &FrictionContext,
) -> Vector3<f64> {
    match e {
        Eval::Slide { mu, viscous } => {
            if s == 0.0 {
                Vector3::zeros()
            } else {
                u_t * (-(mu * pressure + viscous) / s)
            }
        }
        Eval::Stick { limit } => stick(ctx.external_traction, limit * pressure),
    }
}

/// The per-node values [`Friction::tractions`] keeps between its passes.
#[derive(Debug, Clone, Default)]
pub struct TractionWork {
    /// ‖u_t‖ [m/s].
    speed: Vec<f64>,
    /// The law at each node (a placeholder where σ ≤ 0, never read there).
    law: Vec<Eval>,
}

/// The sticking traction: −t_e bounded by `limit` [Pa]; zero when t_e is unknown.
#[inline]
fn stick(t_e: Option<Vector3<f64>>, limit: f64) -> Vector3<f64> {
    match t_e {
        Some(f) => {
            let n = f.norm();
            if n <= limit {
                -f
            } else {
                f * (-limit / n)
            }
        }
        None => Vector3::zeros(),
    }
}

/// The bristle deflection after `dt` [s] of ż = u_t − a·z with u_t and a held (exact):
/// `z₀·e^(−a·dt) + u_t·(1 − e^(−a·dt))/a`, which tends to `z₀ + u_t·dt` as a → 0. Used by
/// the simulation to carry each contact node's deflection through a step (stable
/// whatever a·dt; [`Friction::bristle_relaxation`] gives a).
#[inline]
pub fn bristle_advance(z0: &Vector3<f64>, u_t: &Vector3<f64>, a: f64, dt: f64) -> Vector3<f64> {
    let x = a * dt;
    if x < 1e-12 {
        return z0 + u_t * dt;
    }
    let decay = (-x).exp();
    // (1 − e^(−x))/a = dt·(−expm1(−x))/x, exact for small x
    z0 * decay + u_t * (dt * (-(-x).exp_m1()) / x)
}

#[cfg(test)]
mod tests;
