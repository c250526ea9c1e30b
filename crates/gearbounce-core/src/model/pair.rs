//! The four-degree-of-freedom gear pair: pinion and wheel lateral
//! displacements and rotations (times base radius), all along the line of
//! action, with the pre-twisted input shaft that carries the mean load.

use crate::config::Design;

/// Position and velocity of the four coordinates (m and m/s along the line
/// of action).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Pinion lateral displacement `yp` (m).
    pub pinion_lateral_m: f64,
    /// Wheel lateral displacement `yw` (m).
    pub wheel_lateral_m: f64,
    /// Pinion rotation × base radius `rθp` (m).
    pub pinion_torsion_m: f64,
    /// Wheel rotation × base radius `rθw` (m).
    pub wheel_torsion_m: f64,
    /// Pinion lateral velocity (m/s).
    pub pinion_lateral_m_per_s: f64,
    /// Wheel lateral velocity (m/s).
    pub wheel_lateral_m_per_s: f64,
    /// Pinion torsional velocity at the base radius (m/s).
    pub pinion_torsion_m_per_s: f64,
    /// Wheel torsional velocity at the base radius (m/s).
    pub wheel_torsion_m_per_s: f64,
}

impl State {
    /// Interference at the pitch point, `yp + yw + rθp + rθw` (m; positive
    /// means the teeth are pressed together).
    #[inline]
    pub fn pitch_interference_m(&self) -> f64 {
        self.pinion_lateral_m + self.wheel_lateral_m + self.pinion_torsion_m + self.wheel_torsion_m
    }

    /// Rate of change of the pitch-point interference (m/s; positive while
    /// the teeth close).
    #[inline]
    pub fn relative_velocity_m_per_s(&self) -> f64 {
        self.pinion_lateral_m_per_s
            + self.wheel_lateral_m_per_s
            + self.pinion_torsion_m_per_s
            + self.wheel_torsion_m_per_s
    }

    /// True when every coordinate is finite and within `limit_m` (m) and
    /// every velocity within `limit_m_per_s` (m/s).
    #[inline]
    pub fn is_sane(&self, limit_m: f64, limit_m_per_s: f64) -> bool {
        let x = [
            self.pinion_lateral_m,
            self.wheel_lateral_m,
            self.pinion_torsion_m,
            self.wheel_torsion_m,
        ];
        let v = [
            self.pinion_lateral_m_per_s,
            self.wheel_lateral_m_per_s,
            self.pinion_torsion_m_per_s,
            self.wheel_torsion_m_per_s,
        ];
        x.iter().all(|a| a.abs() <= limit_m) && v.iter().all(|a| a.abs() <= limit_m_per_s)
    }
}

/// Masses, stiffnesses and damping of the pair, with the mean load, built
/// only from a checked design ([`Pair::new`]) and read through its methods:
///
/// ```compile_fail
/// # fn f(pair: &mut gearbounce_core::model::Pair) {
/// pair.mean_load_n = f64::NAN;
/// # }
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// Pinion support stiffness `sp` (N/m).
    sp: f64,
    /// Wheel support stiffness `sw` (N/m).
    sw: f64,
    /// Pinion lateral mass `mp` (kg).
    mp: f64,
    /// Wheel lateral mass `mw` (kg).
    mw: f64,
    /// Pinion shaft stiffness at base radius `Kpr` (N/m).
    kpr: f64,
    /// Wheel shaft stiffness at base radius `Kwr` (N/m).
    kwr: f64,
    /// Pinion inertia at base radius `Iprr` (kg).
    iprr: f64,
    /// Wheel inertia at base radius `Iwrr` (kg).
    iwrr: f64,
    /// Pinion support damping `bp` (N·s/m).
    bp: f64,
    /// Wheel support damping `bw` (N·s/m).
    bw: f64,
    /// Pinion torsional damping `qpr` (N·s/m).
    qpr: f64,
    /// Wheel torsional damping `qwr` (N·s/m).
    qwr: f64,
    /// Mean load `tr` (N).
    mean_load_n: f64,
    /// Pre-twist of the input shaft's outboard end that carries the mean
    /// load, `tr·(1/Kpr + 1/sp + 1/sw + 1/Kwr)` (m).
    pretwist_m: f64,
}

impl Pair {
    /// Pinion support stiffness `sp` (N/m).
    #[inline]
    pub fn sp(&self) -> f64 {
        self.sp
    }

    /// Wheel support stiffness `sw` (N/m).
    #[inline]
    pub fn sw(&self) -> f64 {
        self.sw
    }

    /// Pinion lateral mass `mp` (kg).
    #[inline]
    pub fn mp(&self) -> f64 {
        self.mp
    }

    /// Wheel lateral mass `mw` (kg).
    #[inline]
    pub fn mw(&self) -> f64 {
        self.mw
    }

    /// Pinion shaft stiffness at base radius `Kpr` (N/m).
    #[inline]
    pub fn kpr(&self) -> f64 {
        self.kpr
    }

    /// Wheel shaft stiffness at base radius `Kwr` (N/m).
    #[inline]
    pub fn kwr(&self) -> f64 {
        self.kwr
    }

    /// Pinion inertia at base radius `Iprr` (kg).
    #[inline]
    pub fn iprr(&self) -> f64 {
        self.iprr
    }

    /// Wheel inertia at base radius `Iwrr` (kg).
    #[inline]
    pub fn iwrr(&self) -> f64 {
        self.iwrr
    }

    /// Pinion support damping `bp` (N·s/m).
    #[inline]
    pub fn bp(&self) -> f64 {
        self.bp
    }

    /// Wheel support damping `bw` (N·s/m).
    #[inline]
    pub fn bw(&self) -> f64 {
        self.bw
    }

    /// Pinion torsional damping `qpr` (N·s/m).
    #[inline]
    pub fn qpr(&self) -> f64 {
        self.qpr
    }

    /// Wheel torsional damping `qwr` (N·s/m).
    #[inline]
    pub fn qwr(&self) -> f64 {
        self.qwr
    }

    /// Mean load `tr` (N).
    #[inline]
    pub fn mean_load_n(&self) -> f64 {
        self.mean_load_n
    }

    /// Pre-twist of the input shaft's outboard end that carries the mean /// load, `tr·(1/Kpr + 1/sp + 1/sw + 1/Kwr)` (m).
    #[inline]
    pub fn pretwist_m(&self) -> f64 {
        self.pretwist_m
    }

    /// Builds the pair from a checked design.
    pub fn new(design: &Design) -> Pair {
        let p = design.pinion();
        let w = design.wheel();
        let tr = design.run().mean_load_n();
        let (sp, sw, kpr, kwr) = (
            p.lateral_stiffness_n_per_m(),
            w.lateral_stiffness_n_per_m(),
            p.torsional_stiffness_n_per_m(),
            w.torsional_stiffness_n_per_m(),
        );
        Pair {
            sp,
            sw,
            mp: p.lateral_mass_kg(),
            mw: w.lateral_mass_kg(),
            kpr,
            kwr,
            iprr: p.torsional_mass_kg(),
            iwrr: w.torsional_mass_kg(),
            bp: p.lateral_damping_n_s_per_m(),
            bw: w.lateral_damping_n_s_per_m(),
            qpr: p.torsional_damping_n_s_per_m(),
            qwr: w.torsional_damping_n_s_per_m(),
            mean_load_n: tr,
            pretwist_m: tr * (1.0 / kpr + 1.0 / sp + 1.0 / sw + 1.0 / kwr),
        }
    }

    /// Natural frequencies (Hz) of the four coordinates with the teeth
    /// apart, when nothing couples them: each support and each shaft with
    /// its own mass or inertia, `sqrt(k/m)/2π`, in the order
    /// `[yp, yw, rθp, rθw]`.
    pub fn separated_natural_frequencies_hz(&self) -> [f64; 4] {
        let hz = |k: f64, m: f64| (k / m).sqrt() / (2.0 * std::f64::consts::PI);
        [
            hz(self.sp, self.mp),
            hz(self.sw, self.mw),
            hz(self.kpr, self.iprr),
            hz(self.kwr, self.iwrr),
        ]
    }

    /// The book's start: the static deflected position with the mesh
    /// deflection ignored (so the pitch interference is zero), at rest.
    pub fn static_start(&self) -> State {
        let tr = self.mean_load_n;
        let yp = -tr / self.sp;
        let yw = -tr / self.sw;
        let rthw = -tr / self.kwr;
        let rthp = -yp - yw - rthw;
        State {
            pinion_lateral_m: yp,
            wheel_lateral_m: yw,
            pinion_torsion_m: rthp,
            wheel_torsion_m: rthw,
            ..State::default()
        }
    }

    /// Accelerations `[ÿp, ÿw, r̈θp, r̈θw]` (m/s²) under contact force
    /// `force_n` (N), in the book's order of operations.
    #[inline]
    pub fn accelerations(&self, s: &State, force_n: f64) -> [f64; 4] {
        let f = force_n;
        [
            -(f + self.sp * s.pinion_lateral_m + s.pinion_lateral_m_per_s * self.bp) / self.mp,
            -(f + self.sw * s.wheel_lateral_m + s.wheel_lateral_m_per_s * self.bw) / self.mw,
            -(f + (s.pinion_torsion_m - self.pretwist_m) * self.kpr
                + s.pinion_torsion_m_per_s * self.qpr)
                / self.iprr,
            -(f + s.wheel_torsion_m * self.kwr + s.wheel_torsion_m_per_s * self.qwr) / self.iwrr,
        ]
    }

    /// One semi-implicit Euler step of `dt_s` (s) under contact force
    /// `force_n` (N): velocities first, then positions from the new
    /// velocities.
    #[inline]
    pub fn step(&self, s: &mut State, force_n: f64, dt_s: f64) {
        let [ap, aw, atp, atw] = self.accelerations(s, force_n);
        s.pinion_lateral_m_per_s += ap * dt_s;
        s.wheel_lateral_m_per_s += aw * dt_s;
        s.pinion_lateral_m += s.pinion_lateral_m_per_s * dt_s;
        s.wheel_lateral_m += s.wheel_lateral_m_per_s * dt_s;
        s.pinion_torsion_m_per_s += atp * dt_s;
        s.wheel_torsion_m_per_s += atw * dt_s;
        s.pinion_torsion_m += s.pinion_torsion_m_per_s * dt_s;
        s.wheel_torsion_m += s.wheel_torsion_m_per_s * dt_s;
    }

    /// Force the pinion's bearings carry, `−sp·yp` (N; positive while they
    /// carry the mesh load).
    #[inline]
    pub fn pinion_bearing_force_n(&self, s: &State) -> f64 {
        -self.sp * s.pinion_lateral_m
    }
}
