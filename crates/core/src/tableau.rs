//! Butcher tableaus of the explicit Runge–Kutta methods, as data.
//!
//! Every method dynlab integrates with (except velocity Verlet, see `verlet.rs`) is one
//! of these tableaus fed to the single stage loop in `rk.rs`. A tableau is
//!
//! ```text
//!   c | A            y_{n+1} = y_n + h Σ b_i k_i,
//!   --+----          k_i     = f(t_n + c_i h, y_n + h Σ_{j<i} a_ij k_j),
//!     | b            error   = h Σ e_i k_i   (e = b − b̂, embedded pairs only)
//! ```
//!
//! The coefficients are written as exact rationals where the source gives them so; the
//! order-8 method of Dormand and Prince is published only in decimal form (Hairer's
//! `dop853.f`), and those digits are copied as published. The tests in this file check
//! the row-sum condition `Σ_j a_ij = c_i` and the order conditions up to each method's
//! order (Hairer–Nørsett–Wanner, *Solving ODEs I*, §II.2, Table 2.2).

// DOP853's coefficients keep every digit Hairer published, beyond what f64 holds.
#![allow(clippy::excessive_precision)]

/// How a method estimates its local error, when it has an embedded formula.
#[derive(Debug, Clone, Copy)]
pub enum ErrorEstimate {
    /// A fixed-step method: no error estimate.
    None,
    /// An embedded pair: `err = h Σ e_i k_i` with `e = b − b̂`.
    Embedded {
        /// `b − b̂`, one entry per stage.
        e: &'static [f64],
    },
    /// DOP853's combined estimate (Hairer's `dop853.f`): a 5th-order error `e5` and a
    /// 3rd-order error `e3` mixed as `err5² / sqrt(err5² + 0.01 err3²)`, which keeps the
    /// estimate of order 8 asymptotically but more robust for large steps.
    Dop853 {
        /// Coefficients of the 5th-order error vector.
        e5: &'static [f64],
        /// Coefficients of the 3rd-order error vector.
        e3: &'static [f64],
    },
}

/// How a method interpolates inside a step (its continuous extension).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DenseKind {
    /// Cubic Hermite interpolation from `y_n, y_{n+1}, f_n, f_{n+1}`: third-order local
    /// accuracy, used by every method that publishes no continuous extension of its own
    /// (the fixed-step methods and Bogacki–Shampine, as in scipy's RK23).
    Hermite,
    /// Dormand–Prince 5(4)'s 4th-order continuous extension (Shampine 1986, as in
    /// Hairer's `dopri5.f`, `CONTD5`).
    Dopri5,
    /// DOP853's 7th-order continuous extension, three extra stages (Hairer's `dop853.f`,
    /// `CONTD8`).
    Dop853,
}

/// Default parameters of the step-size controller (Hairer's codes document these).
#[derive(Debug, Clone, Copy)]
pub struct ControllerDefaults {
    /// Exponent β of the stabilised (PI) controller; 0 is the classical controller.
    pub beta: f64,
    /// Smallest allowed ratio h_new / h_old.
    pub fac_min: f64,
    /// Largest allowed ratio h_new / h_old.
    pub fac_max: f64,
    /// Safety factor.
    pub safety: f64,
}

/// An explicit Runge–Kutta method.
#[derive(Debug, Clone, Copy)]
pub struct Tableau {
    /// The name users type (`--method NAME`).
    pub name: &'static str,
    /// Order of the propagated solution.
    pub order: u32,
    /// Order of the embedded solution, for adaptive pairs.
    pub embedded_order: Option<u32>,
    /// Nodes c_i.
    pub c: &'static [f64],
    /// Rows of the strictly lower-triangular matrix A; row i holds a_i0 .. a_i,i−1.
    pub a: &'static [&'static [f64]],
    /// Weights b_i.
    pub b: &'static [f64],
    /// The error estimate.
    pub error: ErrorEstimate,
    /// First same as last: the last stage is evaluated at (t + h, y_{n+1}), so it is the
    /// next step's first stage.
    pub fsal: bool,
    /// The continuous extension.
    pub dense: DenseKind,
    /// Step-size controller defaults (unused by fixed-step runs).
    pub controller: ControllerDefaults,
    /// Where the coefficients come from.
    pub source: &'static str,
}

impl Tableau {
    /// Number of stages.
    pub const fn stages(&self) -> usize {
        self.b.len()
    }

    /// True for methods with an embedded error estimate (they can adapt their step).
    pub const fn is_adaptive(&self) -> bool {
        !matches!(self.error, ErrorEstimate::None)
    }

    /// Order of the continuous extension (see [`DenseKind`]).
    pub const fn dense_order(&self) -> u32 {
        match self.dense {
            DenseKind::Hermite => {
                if self.order < 3 {
                    self.order
                } else {
                    3
                }
            }
            DenseKind::Dopri5 => 4,
            DenseKind::Dop853 => 7,
        }
    }
}

/// No controller: fixed-step methods.
const FIXED: ControllerDefaults = ControllerDefaults {
    beta: 0.0,
    fac_min: 1.0,
    fac_max: 1.0,
    safety: 1.0,
};

/// Explicit (forward) Euler: y_{n+1} = y_n + h f(t_n, y_n). Euler (1768); HNW I §I.7.
pub const EULER: Tableau = Tableau {
    name: "euler",
    order: 1,
    embedded_order: None,
    c: &[0.0],
    a: &[&[]],
    b: &[1.0],
    error: ErrorEstimate::None,
    fsal: false,
    dense: DenseKind::Hermite,
    controller: FIXED,
    source: "Euler 1768; Hairer–Nørsett–Wanner I, §I.7",
};

/// Heun's method, the explicit trapezoidal rule (the paper's "modified Euler"):
/// predictor y* = y_n + h f(t_n, y_n), corrector y_{n+1} = y_n + h/2 (f(t_n, y_n) + f(t_{n+1}, y*)).
/// Heun (1900); HNW I §II.1, Table 1.1.
pub const HEUN: Tableau = Tableau {
    name: "heun",
    order: 2,
    embedded_order: None,
    c: &[0.0, 1.0],
    a: &[&[], &[1.0]],
    b: &[0.5, 0.5],
    error: ErrorEstimate::None,
    fsal: false,
    dense: DenseKind::Hermite,
    controller: FIXED,
    source: "Heun 1900; Hairer–Nørsett–Wanner I, §II.1",
};

/// The explicit midpoint rule (Runge 1895): k2 = f(t + h/2, y + h/2 k1), y_{n+1} = y_n + h k2.
pub const MIDPOINT: Tableau = Tableau {
    name: "midpoint",
    order: 2,
    embedded_order: None,
    c: &[0.0, 0.5],
    a: &[&[], &[0.5]],
    b: &[0.0, 1.0],
    error: ErrorEstimate::None,
    fsal: false,
    dense: DenseKind::Hermite,
    controller: FIXED,
    source: "Runge 1895; Hairer–Nørsett–Wanner I, §II.1, eq. (1.6)",
};

/// The classical fourth-order method of Kutta (1901); HNW I §II.1, Table 1.2 (left).
pub const RK4: Tableau = Tableau {
    name: "rk4",
    order: 4,
    embedded_order: None,
    c: &[0.0, 0.5, 0.5, 1.0],
    a: &[&[], &[0.5], &[0.0, 0.5], &[0.0, 0.0, 1.0]],
    b: &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
    error: ErrorEstimate::None,
    fsal: false,
    dense: DenseKind::Hermite,
    controller: FIXED,
    source: "Kutta 1901; Hairer–Nørsett–Wanner I, §II.1, Table 1.2",
};

/// Bogacki–Shampine 3(2), FSAL. Bogacki & Shampine, Appl. Math. Lett. 2 (1989) 321–325.
pub const BS23: Tableau = Tableau {
    name: "bs23",
    order: 3,
    embedded_order: Some(2),
    c: &[0.0, 0.5, 0.75, 1.0],
    a: &[
        &[],
        &[0.5],
        &[0.0, 0.75],
        &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0],
    ],
    b: &[2.0 / 9.0, 1.0 / 3.0, 4.0 / 9.0, 0.0],
    // b̂ = (7/24, 1/4, 1/3, 1/8)
    error: ErrorEstimate::Embedded {
        e: &[
            2.0 / 9.0 - 7.0 / 24.0,
            1.0 / 3.0 - 1.0 / 4.0,
            4.0 / 9.0 - 1.0 / 3.0,
            -1.0 / 8.0,
        ],
    },
    fsal: true,
    dense: DenseKind::Hermite,
    controller: ControllerDefaults {
        beta: 0.0,
        fac_min: 0.2,
        fac_max: 10.0,
        safety: 0.9,
    },
    source: "Bogacki & Shampine, Appl. Math. Lett. 2 (1989) 321-325",
};

/// Dormand–Prince 5(4), FSAL, with Shampine's 4th-order continuous extension.
/// Dormand & Prince, J. Comp. Appl. Math. 6 (1980) 19–26; HNW I §II.5, Table 5.2;
/// controller defaults of Hairer's `dopri5.f` (β = 0.04, 0.2 ≤ h_new/h ≤ 10, safety 0.9).
pub const DOPRI5: Tableau = Tableau {
    name: "dopri5",
    order: 5,
    embedded_order: Some(4),
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        &[],
        &[1.0 / 5.0],
        &[3.0 / 40.0, 9.0 / 40.0],
        &[44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0],
        &[
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
        ],
        &[
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
        ],
        &[
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
    // e = b − b̂, b̂ = (5179/57600, 0, 7571/16695, 393/640, −92097/339200, 187/2100, 1/40)
    error: ErrorEstimate::Embedded {
        e: &[
            71.0 / 57600.0,
            0.0,
            -71.0 / 16695.0,
            71.0 / 1920.0,
            -17253.0 / 339200.0,
            22.0 / 525.0,
            -1.0 / 40.0,
        ],
    },
    fsal: true,
    dense: DenseKind::Dopri5,
    controller: ControllerDefaults {
        beta: 0.04,
        fac_min: 0.2,
        fac_max: 10.0,
        safety: 0.9,
    },
    source: "Dormand & Prince 1980; Hairer–Nørsett–Wanner I, §II.5, Table 5.2; dopri5.f",
};

/// Shampine's dense-output coefficients for DOPRI5 (Hairer's `dopri5.f`, D1..D7).
pub(crate) const DOPRI5_DENSE: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// DOP853: Dormand–Prince 8(5,3), 12 stages, plus f(t + h, y_{n+1}) for the next step.
/// Coefficients as published in Hairer's `dop853.f` (HNW I §II.10); controller defaults of
/// that code (β = 0, 1/3 ≤ h_new/h ≤ 6, safety 0.9).
pub const DOP853: Tableau = Tableau {
    name: "dop853",
    order: 8,
    embedded_order: Some(5),
    c: &[
        0.0,
        0.526001519587677318785587544488e-01,
        0.789002279381515978178381316732e-01,
        0.118350341907227396726757197510e+00,
        0.281649658092772603273242802490e+00,
        0.333333333333333333333333333333e+00,
        0.25e+00,
        0.307692307692307692307692307692e+00,
        0.651282051282051282051282051282e+00,
        0.6e+00,
        0.857142857142857142857142857142e+00,
        1.0,
    ],
    a: &[
        &[],
        &[5.26001519587677318785587544488e-2],
        &[
            1.97250569845378994544595329183e-2,
            5.91751709536136983633785987549e-2,
        ],
        &[
            2.95875854768068491816892993775e-2,
            0.0,
            8.87627564304205475450678981324e-2,
        ],
        &[
            2.41365134159266685502369798665e-1,
            0.0,
            -8.84549479328286085344864962717e-1,
            9.24834003261792003115737966543e-1,
        ],
        &[
            3.7037037037037037037037037037e-2,
            0.0,
            0.0,
            1.70828608729473871279604482173e-1,
            1.25467687566822425016691814123e-1,
        ],
        &[
            3.7109375e-2,
            0.0,
            0.0,
            1.70252211019544039314978060272e-1,
            6.02165389804559606850219397283e-2,
            -1.7578125e-2,
        ],
        &[
            3.70920001185047927108779319836e-2,
            0.0,
            0.0,
            1.70383925712239993810214054705e-1,
            1.07262030446373284651809199168e-1,
            -1.53194377486244017527936158236e-2,
            8.27378916381402288758473766002e-3,
        ],
        &[
            6.24110958716075717114429577812e-1,
            0.0,
            0.0,
            -3.36089262944694129406857109825e0,
            -8.68219346841726006818189891453e-1,
            2.75920996994467083049415600797e1,
            2.01540675504778934086186788979e1,
            -4.34898841810699588477366255144e1,
        ],
        &[
            4.77662536438264365890433908527e-1,
            0.0,
            0.0,
            -2.48811461997166764192642586468e0,
            -5.90290826836842996371446475743e-1,
            2.12300514481811942347288949897e1,
            1.52792336328824235832596922938e1,
            -3.32882109689848629194453265587e1,
            -2.03312017085086261358222928593e-2,
        ],
        &[
            -9.3714243008598732571704021658e-1,
            0.0,
            0.0,
            5.18637242884406370830023853209e0,
            1.09143734899672957818500254654e0,
            -8.14978701074692612513997267357e0,
            -1.85200656599969598641566180701e1,
            2.27394870993505042818970056734e1,
            2.49360555267965238987089396762e0,
            -3.0467644718982195003823669022e0,
        ],
        &[
            2.27331014751653820792359768449e0,
            0.0,
            0.0,
            -1.05344954667372501984066689879e1,
            -2.00087205822486249909675718444e0,
            -1.79589318631187989172765950534e1,
            2.79488845294199600508499808837e1,
            -2.85899827713502369474065508674e0,
            -8.87285693353062954433549289258e0,
            1.23605671757943030647266201528e1,
            6.43392746015763530355970484046e-1,
        ],
    ],
    b: &DOP853_B,
    error: ErrorEstimate::Dop853 {
        e5: &[
            0.1312004499419488073250102996e-01,
            0.0,
            0.0,
            0.0,
            0.0,
            -0.1225156446376204440720569753e+01,
            -0.4957589496572501915214079952e+00,
            0.1664377182454986536961530415e+01,
            -0.3503288487499736816886487290e+00,
            0.3341791187130174790297318841e+00,
            0.8192320648511571246570742613e-01,
            -0.2235530786388629525884427845e-01,
        ],
        // b − b̂₃ with b̂₃ = bhh1 at stage 1, bhh2 at stage 9, bhh3 at stage 12.
        e3: &[
            DOP853_B[0] - 0.244094488188976377952755905512e+00,
            0.0,
            0.0,
            0.0,
            0.0,
            DOP853_B[5],
            DOP853_B[6],
            DOP853_B[7],
            DOP853_B[8] - 0.733846688281611857341361741547e+00,
            DOP853_B[9],
            DOP853_B[10],
            DOP853_B[11] - 0.220588235294117647058823529412e-01,
        ],
    },
    fsal: false,
    dense: DenseKind::Dop853,
    controller: ControllerDefaults {
        beta: 0.0,
        fac_min: 0.333,
        fac_max: 6.0,
        safety: 0.9,
    },
    source: "Dormand & Prince; Hairer–Nørsett–Wanner I, §II.10; dop853.f",
};

const DOP853_B: [f64; 12] = [
    5.42937341165687622380535766363e-2,
    0.0,
    0.0,
    0.0,
    0.0,
    4.45031289275240888144113950566e0,
    1.89151789931450038304281599044e0,
    -5.8012039600105847814672114227e0,
    3.1116436695781989440891606237e-1,
    -1.52160949662516078556178806805e-1,
    2.01365400804030348374776537501e-1,
    4.47106157277725905176885569043e-2,
];

/// The three extra stages of DOP853's dense output (stages 14–16; stage 13 is
/// f(t + h, y_{n+1})). Row i holds the coefficients on stages 1..=13 (+ the previous
/// extra stages), from Hairer's `dop853.f`.
pub(crate) const DOP853_EXTRA_C: [f64; 3] = [0.1, 0.2, 7.0 / 9.0];
pub(crate) const DOP853_EXTRA_A: [[f64; 15]; 3] = [
    [
        5.61675022830479523392909219681e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        2.53500210216624811088794765333e-1,
        -2.46239037470802489917441475441e-1,
        -1.24191423263816360469010140626e-1,
        1.5329179827876569731206322685e-1,
        8.20105229563468988491666602057e-3,
        7.56789766054569976138603589584e-3,
        -8.298e-3,
        0.0,
        0.0,
    ],
    [
        3.18346481635021405060768473261e-2,
        0.0,
        0.0,
        0.0,
        0.0,
        2.83009096723667755288322961402e-2,
        5.35419883074385676223797384372e-2,
        -5.49237485713909884646569340306e-2,
        0.0,
        0.0,
        -1.08347328697249322858509316994e-4,
        3.82571090835658412954920192323e-4,
        -3.40465008687404560802977114492e-4,
        1.41312443674632500278074618366e-1,
        0.0,
    ],
    [
        -4.28896301583791923408573538692e-1,
        0.0,
        0.0,
        0.0,
        0.0,
        -4.69762141536116384314449447206e0,
        7.68342119606259904184240953878e0,
        4.06898981839711007970213554331e0,
        3.56727187455281109270669543021e-1,
        0.0,
        0.0,
        0.0,
        -1.39902416515901462129418009734e-3,
        2.9475147891527723389556272149e0,
        -9.15095847217987001081870187138e0,
    ],
];

/// DOP853 dense-output coefficients d_{4..7, j} on the 16 stages (1..=12, 13 = f_{n+1},
/// 14..=16 the extra stages), from Hairer's `dop853.f`.
pub(crate) const DOP853_DENSE_D: [[f64; 16]; 4] = [
    [
        -0.84289382761090128651353491142e+01,
        0.0,
        0.0,
        0.0,
        0.0,
        0.56671495351937776962531783590e+00,
        -0.30689499459498916912797304727e+01,
        0.23846676565120698287728149680e+01,
        0.21170345824450282767155149946e+01,
        -0.87139158377797299206789907490e+00,
        0.22404374302607882758541771650e+01,
        0.63157877876946881815570249290e+00,
        -0.88990336451333310820698117400e-01,
        0.18148505520854727256656404962e+02,
        -0.91946323924783554000451984436e+01,
        -0.44360363875948939664310572000e+01,
    ],
    [
        0.10427508642579134603413151009e+02,
        0.0,
        0.0,
        0.0,
        0.0,
        0.24228349177525818288430175319e+03,
        0.16520045171727028198505394887e+03,
        -0.37454675472269020279518312152e+03,
        -0.22113666853125306036270938578e+02,
        0.77334326684722638389603898808e+01,
        -0.30674084731089398182061213626e+02,
        -0.93321305264302278729567221706e+01,
        0.15697238121770843886131091075e+02,
        -0.31139403219565177677282850411e+02,
        -0.93529243588444783865713862664e+01,
        0.35816841486394083752465898540e+02,
    ],
    [
        0.19985053242002433820987653617e+02,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.38703730874935176555105901742e+03,
        -0.18917813819516756882830838328e+03,
        0.52780815920542364900561016686e+03,
        -0.11573902539959630126141871134e+02,
        0.68812326946963000169666922661e+01,
        -0.10006050966910838403183860980e+01,
        0.77771377980534432092869265740e+00,
        -0.27782057523535084065932004339e+01,
        -0.60196695231264120758267380846e+02,
        0.84320405506677161018159903784e+02,
        0.11992291136182789328035130030e+02,
    ],
    [
        -0.25693933462703749003312586129e+02,
        0.0,
        0.0,
        0.0,
        0.0,
        -0.15418974869023643374053993627e+03,
        -0.23152937917604549567536039109e+03,
        0.35763911791061412378285349910e+03,
        0.93405324183624310003907691704e+02,
        -0.37458323136451633156875139351e+02,
        0.10409964950896230045147246184e+03,
        0.29840293426660503123344363579e+02,
        -0.43533456590011143754432175058e+02,
        0.96324553959188282948394950600e+02,
        -0.39177261675615439165231486172e+02,
        -0.14972683625798562581422125276e+03,
    ],
];

/// Every tableau, in the order `dynlab` lists them.
pub const ALL: [&Tableau; 7] = [&EULER, &HEUN, &MIDPOINT, &RK4, &BS23, &DOPRI5, &DOP853];

#[cfg(test)]
mod tests {
    use super::*;

    /// Σ_i b_i Φ_i(t) for the order condition of rooted tree t, against 1/γ(t)
    /// (HNW I, Table 2.2). Conditions up to order 5 are written out; for order 8 we
    /// check the "bushy" and "tall" families, which exercise every A entry.
    fn cond(t: &Tableau, phi: impl Fn(usize) -> f64) -> f64 {
        (0..t.stages()).map(|i| t.b[i] * phi(i)).sum()
    }

    fn a(t: &Tableau, i: usize, j: usize) -> f64 {
        t.a[i].get(j).copied().unwrap_or(0.0)
    }

    /// Σ_j a_ij c_j^q.
    fn ac(t: &Tableau, i: usize, q: i32) -> f64 {
        (0..t.stages()).map(|j| a(t, i, j) * t.c[j].powi(q)).sum()
    }

    #[test]
    fn rows_sum_to_nodes() {
        for t in ALL {
            assert_eq!(t.a.len(), t.stages(), "{}", t.name);
            assert_eq!(t.c.len(), t.stages(), "{}", t.name);
            for i in 0..t.stages() {
                assert_eq!(t.a[i].len(), i, "{} row {i}", t.name);
                let s: f64 = t.a[i].iter().sum();
                assert!(
                    (s - t.c[i]).abs() < 1e-14,
                    "{} row {i}: {s} vs {}",
                    t.name,
                    t.c[i]
                );
            }
        }
    }

    #[test]
    fn order_conditions_hold_up_to_each_order() {
        for t in ALL {
            let p = t.order;
            let tol = 1e-13;
            let check = |name: &str, got: f64, want: f64| {
                assert!(
                    (got - want).abs() < tol,
                    "{} {name}: {got} vs {want}",
                    t.name
                );
            };
            check("Σb = 1", cond(t, |_| 1.0), 1.0);
            if p >= 2 {
                check("Σbc = 1/2", cond(t, |i| t.c[i]), 0.5);
            }
            if p >= 3 {
                check("Σbc² = 1/3", cond(t, |i| t.c[i].powi(2)), 1.0 / 3.0);
                check("Σbac = 1/6", cond(t, |i| ac(t, i, 1)), 1.0 / 6.0);
            }
            if p >= 4 {
                check("Σbc³", cond(t, |i| t.c[i].powi(3)), 0.25);
                check("Σbcac", cond(t, |i| t.c[i] * ac(t, i, 1)), 1.0 / 8.0);
                check("Σbac²", cond(t, |i| ac(t, i, 2)), 1.0 / 12.0);
                let aac = |i: usize| {
                    (0..t.stages())
                        .map(|j| a(t, i, j) * ac(t, j, 1))
                        .sum::<f64>()
                };
                check("Σbaac", cond(t, aac), 1.0 / 24.0);
            }
            if p >= 5 {
                // Bushy trees Σ b c^q = 1/(q+1) and Σ b a c^q = 1/((q+1)(q+2)) for all q < p.
                for q in 4..p as i32 {
                    check("Σbc^q", cond(t, |i| t.c[i].powi(q)), 1.0 / (q as f64 + 1.0));
                }
                for q in 1..(p as i32 - 1) {
                    let want = 1.0 / ((q as f64 + 1.0) * (q as f64 + 2.0));
                    check("Σbac^q", cond(t, |i| ac(t, i, q)), want);
                }
                // The tall tree of order p: Σ b a a … a c = 1/p!.
                let mut v: Vec<f64> = t.c.to_vec();
                let mut fact = 2.0;
                for k in 3..=p {
                    v = (0..t.stages())
                        .map(|i| (0..t.stages()).map(|j| a(t, i, j) * v[j]).sum())
                        .collect();
                    fact *= k as f64;
                    let got: f64 = (0..t.stages()).map(|i| t.b[i] * v[i]).sum();
                    check("tall tree", got, 1.0 / fact);
                }
            }
        }
    }

    #[test]
    fn embedded_weights_have_their_own_order() {
        // b̂ = b − e must satisfy the conditions of the embedded order and fail the next.
        for t in [&BS23, &DOPRI5] {
            let ErrorEstimate::Embedded { e } = t.error else {
                unreachable!()
            };
            let bh: Vec<f64> = t.b.iter().zip(e).map(|(b, e)| b - e).collect();
            let q = t.embedded_order.unwrap() as i32;
            let sum = |f: &dyn Fn(usize) -> f64| (0..t.stages()).map(|i| bh[i] * f(i)).sum::<f64>();
            for k in 0..q {
                let got = sum(&|i| t.c[i].powi(k));
                assert!(
                    (got - 1.0 / (k as f64 + 1.0)).abs() < 1e-14,
                    "{} b̂c^{k}",
                    t.name
                );
            }
            let next = sum(&|i| t.c[i].powi(q));
            assert!(
                (next - 1.0 / (q as f64 + 1.0)).abs() > 1e-6,
                "{} is not of higher order",
                t.name
            );
        }
    }

    #[test]
    fn fsal_methods_end_with_the_weights() {
        for t in ALL.iter().filter(|t| t.fsal) {
            let last = t.a[t.stages() - 1];
            for (j, &aj) in last.iter().enumerate() {
                assert_eq!(aj, t.b[j], "{} a_s{j}", t.name);
            }
            assert_eq!(t.c[t.stages() - 1], 1.0);
        }
    }
}
