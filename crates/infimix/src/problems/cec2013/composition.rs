//! The composition functions CF1 to CF4 of the CEC 2013 niching benchmark and
//! their component functions.
//!
//! Li, Engelbrecht and Epitropakis (2013), "Benchmark Functions for CEC'2013
//! Special Session and Competition on Niching Methods for Multimodal Function
//! Optimization", section 2.9 (after Liang, Suganthan and Deb 2005), in the
//! form of the report's reference code. A composition of `n` minimised basic
//! functions `g_1..g_n`, each centred on its own optimum `o_i`:
//!
//! 1. weights `w_i = exp(-||x - o_i||^2 / (2 D sigma_i^2))`; with `w_max` the
//!    largest (the first one in case of ties), every other weight is multiplied
//!    by `1 - w_max^10`; then they are normalised to sum to 1 (all `1/n` if
//!    they sum to 0);
//! 2. transformed points `z_i = ((x - o_i) / lambda_i) M_i`, a row vector times
//!    the `D x D` matrix `M_i` (`z_k = sum_j t_j M_i[j][k]`);
//! 3. normalisers `gmax_i = g_i(((5, ..., 5) / lambda_i) M_i)`;
//! 4. the reward `CF(x) = -sum_i w_i 2000 g_i(z_i) / gmax_i` (all biases 0).
//!
//! Each `o_i` is a global maximum with value 0, since every `g_i >= 0` with
//! `g_i(0) = 0`, and `w_i = 1`, `w_j = 0` at `x = o_i`.

use std::f64::consts::PI;
use std::sync::OnceLock;

use crate::error::{Error, Result};

/// A component function of the compositions, minimised, with minimum 0 at 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Component {
    /// Sphere, `sum z_i^2`.
    Sphere,
    /// Rastrigin, `sum (z_i^2 - 10 cos(2 pi z_i) + 10)`.
    Rastrigin,
    /// Griewank, `sum z_i^2 / 4000 - prod_i cos(z_i / sqrt(i)) + 1`, i from 1.
    Griewank,
    /// Weierstrass with `a = 0.5`, `b = 3`, `kmax = 20`:
    /// `sum_i sum_k a^k cos(2 pi b^k (z_i + 0.5)) - D sum_k a^k cos(pi b^k)`.
    Weierstrass,
    /// Expanded Griewank of Rosenbrock (EF8F2),
    /// `sum_{i=1..D} F8(F2(z_i + 1, z_{i+1} + 1))` with the last pair wrapping
    /// round to `(z_D, z_1)`, `F2(a, b) = 100 (a^2 - b)^2 + (1 - a)^2` and
    /// `F8(s) = 1 + s^2 / 4000 - cos(s)`. The `+1` shift is the reference
    /// code's (the PDF omits it).
    ExpandedGriewankRosenbrock,
}

impl Component {
    /// The component's value at `z`.
    pub fn evaluate(self, z: &[f64]) -> f64 {
        match self {
            Component::Sphere => sphere(z),
            Component::Rastrigin => rastrigin(z),
            Component::Griewank => griewank(z),
            Component::Weierstrass => weierstrass(z),
            Component::ExpandedGriewankRosenbrock => ef8f2(z),
        }
    }
}

/// Sphere, `sum z_i^2`.
pub fn sphere(z: &[f64]) -> f64 {
    z.iter().map(|v| v * v).sum()
}

/// Rastrigin, `sum (z_i^2 - 10 cos(2 pi z_i) + 10)`.
pub fn rastrigin(z: &[f64]) -> f64 {
    let mut s = 0.0;
    for &v in z {
        s += v * v - 10.0 * (2.0 * PI * v).cos() + 10.0;
    }
    s
}

/// Griewank, `1 + sum z_i^2 / 4000 - prod_i cos(z_i / sqrt(i))`, i from 1.
pub fn griewank(z: &[f64]) -> f64 {
    let mut sum = 0.0;
    let mut prod = 1.0;
    for (i, &v) in z.iter().enumerate() {
        sum += v * v / 4000.0;
        prod *= (v / (1.0 + i as f64).sqrt()).cos();
    }
    1.0 + sum - prod
}

/// The number of terms `kmax + 1` of the Weierstrass sums.
const WEIERSTRASS_TERMS: usize = 21;

/// `base^k`, k = 0..20, by repeated multiplication (exact for 0.5 and 3).
const fn weierstrass_powers(base: f64) -> [f64; WEIERSTRASS_TERMS] {
    let mut a = [0.0; WEIERSTRASS_TERMS];
    let mut k = 0;
    let mut v = 1.0;
    while k < WEIERSTRASS_TERMS {
        a[k] = v;
        v *= base;
        k += 1;
    }
    a
}

/// `a^k = 0.5^k`, k = 0..20 (exact).
const WEIERSTRASS_AMPLITUDE: [f64; WEIERSTRASS_TERMS] = weierstrass_powers(0.5);

/// The number of exactly evaluated terms, k = 0, 4, ..., 20.
const WEIERSTRASS_BLOCKS: usize = 6;

/// `3^k`, k = 0..20 (exact).
const WEIERSTRASS_POW3: [f64; WEIERSTRASS_TERMS] = weierstrass_powers(3.0);

/// `2^-s` for `0 <= s <= 1022`, exactly.
fn pow2_neg(s: u32) -> f64 {
    f64::from_bits(u64::from(1023 - s) << 52)
}

/// The relative error `(pi_f64 - pi) / pi` of the `f64` value of pi,
/// `-1.2246467991473532e-16 / pi` (`pi - pi_f64 = sin(pi_f64)` to 1e-32).
const PI_F64_RELATIVE_ERROR: f64 = -1.224_646_799_147_353_2e-16 / PI;

/// `sum_{k=0..20} a^k cos(2 pi 3^k u)` for one coordinate `u = z_i + 0.5`, in
/// the reference code's sense.
///
/// The reference code evaluates `cos(2 PI 3^k u)` in long double but with the
/// double constant `PI`, so its frequencies are `2 pi_f64 3^k`, off by a
/// relative 3.9e-17, which at `k = 20` moves the argument by up to 1e-6 |u|
/// radians. (This model of the reference, with `u` itself in `f64`,
/// reproduces its check values at (1, ..., 1) of problems 11 to 20 to 5e-15
/// relative; the direct `f64` formula is off by up to 6e-12, and the exact
/// function with the true pi by up to 1e-11.) A direct `f64` evaluation adds
/// its own rounding of the argument, of the same size, and sends glibc's
/// `cos` into its slow argument reduction. Here the reduction is exact instead: `u = m 2^-s` with an
/// integer `m`, so the fractional part of `3^k u` is `(3^k m mod 2^s) 2^-s`,
/// carried from `k` to `k + 1` in integer arithmetic; the reference's
/// frequency offset is added as `3^k u (pi_f64 - pi) / pi` turns, and only
/// `cos(2 pi theta)` with `|theta| <= 1/2` is evaluated, at every fourth `k`
/// only: the three terms in between follow by cubing `e^{i phi}`. This
/// reproduces the reference at the `f64` point `u` to about 1e-15 per term,
/// better than the direct `f64` formula does, with 6 instead of 21 calls of
/// `sin_cos` on small arguments instead of `cos` on large ones.
fn weierstrass_coordinate(u: f64) -> f64 {
    if !u.is_finite() {
        return f64::NAN;
    }
    // cos is even and 3^k u mod 1 depends only on |u|.
    let abs_u = u.abs();
    let bits = abs_u.to_bits();
    let exponent = (bits >> 52) as i64;
    let fraction = bits & ((1u64 << 52) - 1);
    let (mut m, mut q) = if exponent == 0 {
        (fraction, -1074i64)
    } else {
        (fraction | (1u64 << 52), exponent - 1075)
    };
    if m == 0 {
        return WEIERSTRASS_AMPLITUDE.iter().sum();
    }
    let tz = m.trailing_zeros();
    m >>= tz;
    q += i64::from(tz);
    // frac(3^k |u|) at k = 0, 4, ..., 20, exactly (then rounded to f64).
    let mut theta = [0.0; WEIERSTRASS_BLOCKS];
    if q >= 0 {
        // An integer: every fractional part is 0.
    } else if -q <= 57 {
        // u = m 2^-s with m odd < 2^53; residues below 2^57, 81 t < 2^64.
        let s = (-q) as u32;
        let mask = (1u64 << s) - 1;
        let scale = pow2_neg(s);
        let mut t = m & mask;
        for th in &mut theta {
            *th = t as f64 * scale;
            t = (81 * t) & mask;
        }
    } else if -q <= 120 {
        let s = (-q) as u32;
        let mask = (1u128 << s) - 1;
        let scale = pow2_neg(s);
        let mut t = u128::from(m) & mask;
        for th in &mut theta {
            *th = t as f64 * scale;
            t = (81 * t) & mask;
        }
    } else {
        // |u| < 2^-67: 3^20 |u| < 1e-10 needs no reduction.
        for (b, th) in theta.iter_mut().enumerate() {
            *th = abs_u * WEIERSTRASS_POW3[4 * b];
        }
    }
    // Turns of term k: frac(3^k |u|) + 3^k |u| (pi_f64 - pi) / pi. Exact
    // sine and cosine at k = 0, 4, ..., 20; in between, e^{3 i phi} =
    // (e^{i phi})^3, which triples the error of 1e-16 at most three times.
    let mut sum = 0.0;
    for (b, &th) in theta.iter().enumerate() {
        let k0 = 4 * b;
        let turns = th + abs_u * WEIERSTRASS_POW3[k0] * PI_F64_RELATIVE_ERROR;
        let centred = if turns > 0.5 { turns - 1.0 } else { turns };
        let (mut sn, mut cs) = (std::f64::consts::TAU * centred).sin_cos();
        sum += WEIERSTRASS_AMPLITUDE[k0] * cs;
        for a in WEIERSTRASS_AMPLITUDE
            .iter()
            .take(WEIERSTRASS_TERMS.min(k0 + 4))
            .skip(k0 + 1)
        {
            let (c2, s2) = (cs * cs, sn * sn);
            let c3 = cs * (c2 - 3.0 * s2);
            let s3 = sn * (3.0 * c2 - s2);
            cs = c3;
            sn = s3;
            sum += a * cs;
        }
    }
    sum
}

/// `sum_k a^k cos(pi b^k)`, one coordinate's sum at `z = 0` (that is,
/// `-(2 - 2^-20)`), computed as the sums it is subtracted from.
fn weierstrass_offset() -> f64 {
    static OFFSET: OnceLock<f64> = OnceLock::new();
    *OFFSET.get_or_init(|| weierstrass_coordinate(0.5))
}

/// Weierstrass (a = 0.5, b = 3, kmax = 20),
/// `sum_i sum_{k=0..20} a^k cos(2 pi b^k (z_i + 0.5)) - D sum_k a^k cos(pi b^k)`;
/// exactly 0 at `z = 0`. The cosines are evaluated with exact argument
/// reduction (see the source of `weierstrass_coordinate`).
pub fn weierstrass(z: &[f64]) -> f64 {
    let mut result = 0.0;
    for &v in z {
        result += weierstrass_coordinate(v + 0.5);
    }
    result - z.len() as f64 * weierstrass_offset()
}

/// The Weierstrass function as the reference code writes it, with the
/// cosines of the large arguments `2 pi 3^k (z_i + 0.5)` evaluated directly
/// (for tests of [`weierstrass`]).
#[cfg(test)]
fn weierstrass_direct(z: &[f64]) -> f64 {
    let mut result = 0.0;
    for &v in z {
        let mut s = 0.0;
        for (k, a) in WEIERSTRASS_AMPLITUDE.iter().enumerate() {
            s += a * (2.0 * PI * 3.0f64.powi(k as i32) * (v + 0.5)).cos();
        }
        result += s;
    }
    let mut offset = 0.0;
    for (k, a) in WEIERSTRASS_AMPLITUDE.iter().enumerate() {
        offset += a * (2.0 * PI * 3.0f64.powi(k as i32) * 0.5).cos();
    }
    result - z.len() as f64 * offset
}

/// `F8(F2(a, b))` with `F2(a, b) = 100 (a^2 - b)^2 + (1 - a)^2`,
/// `F8(s) = 1 + s^2 / 4000 - cos(s)`.
fn f8f2(a: f64, b: f64) -> f64 {
    let p = a * a - b;
    let q = 1.0 - a;
    let f2 = 100.0 * p * p + q * q;
    1.0 + f2 * f2 / 4000.0 - f2.cos()
}

/// Expanded Griewank of Rosenbrock, `sum_i F8(F2(z_i + 1, z_{i+1} + 1))`, the
/// last pair being `(z_D + 1, z_1 + 1)`; 0 for an empty `z`.
pub fn ef8f2(z: &[f64]) -> f64 {
    let d = z.len();
    if d == 0 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..d - 1 {
        s += f8f2(z[i] + 1.0, z[i + 1] + 1.0);
    }
    s + f8f2(z[d - 1] + 1.0, z[0] + 1.0)
}

/// Which of the four compositions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CompositionKind {
    /// CF1: Griewank x2, Weierstrass x2, sphere x2; sigma 1; lambda 1, 1, 8, 8,
    /// 1/5, 1/5; identity matrices.
    Cf1,
    /// CF2: Rastrigin x2, Weierstrass x2, Griewank x2, sphere x2; sigma 1;
    /// lambda 1, 1, 10, 10, 1/10, 1/10, 1/7, 1/7; identity matrices.
    Cf2,
    /// CF3: EF8F2 x2, Weierstrass x2, Griewank x2; sigma 1, 1, 2, 2, 2, 2;
    /// lambda 1/4, 1/10, 2, 1, 2, 5; matrices from `CF3_M_D{D}.dat`.
    Cf3,
    /// CF4: Rastrigin x2, EF8F2 x2, Weierstrass x2, Griewank x2; sigma 1, 1, 1,
    /// 1, 1, 2, 2, 2; lambda 4, 1, 4, 1, 1/10, 1/5, 1/10, 1/40; matrices from
    /// `CF4_M_D{D}.dat`.
    Cf4,
}

/// The largest number of components of a composition (CF2 and CF4).
pub const MAX_COMPONENTS: usize = 8;

/// The constant `C = 2000` scaling every normalised component.
pub const COMPOSITION_C: f64 = 2000.0;

use Component::{ExpandedGriewankRosenbrock as Ef8f2, Griewank, Rastrigin, Sphere, Weierstrass};

impl CompositionKind {
    /// 1 to 4 for CF1 to CF4.
    pub fn index(self) -> usize {
        match self {
            CompositionKind::Cf1 => 1,
            CompositionKind::Cf2 => 2,
            CompositionKind::Cf3 => 3,
            CompositionKind::Cf4 => 4,
        }
    }

    /// The component functions `g_i`, in order.
    #[rustfmt::skip]
    pub fn components(self) -> &'static [Component] {
        match self {
            CompositionKind::Cf1 => &[Griewank, Griewank, Weierstrass, Weierstrass, Sphere, Sphere],
            CompositionKind::Cf2 => &[Rastrigin, Rastrigin, Weierstrass, Weierstrass, Griewank, Griewank, Sphere, Sphere],
            CompositionKind::Cf3 => &[Ef8f2, Ef8f2, Weierstrass, Weierstrass, Griewank, Griewank],
            CompositionKind::Cf4 => &[Rastrigin, Rastrigin, Ef8f2, Ef8f2, Weierstrass, Weierstrass, Griewank, Griewank],
        }
    }

    /// The number `n` of components (and of global optima).
    pub fn n_components(self) -> usize {
        self.components().len()
    }

    /// The widths `sigma_i` of the weights.
    pub fn sigmas(self) -> &'static [f64] {
        match self {
            CompositionKind::Cf1 => &[1.0; 6],
            CompositionKind::Cf2 => &[1.0; 8],
            CompositionKind::Cf3 => &[1.0, 1.0, 2.0, 2.0, 2.0, 2.0],
            CompositionKind::Cf4 => &[1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0],
        }
    }

    /// The stretches `lambda_i`.
    pub fn lambdas(self) -> &'static [f64] {
        match self {
            CompositionKind::Cf1 => &[1.0, 1.0, 8.0, 8.0, 1.0 / 5.0, 1.0 / 5.0],
            CompositionKind::Cf2 => &[
                1.0,
                1.0,
                10.0,
                10.0,
                1.0 / 10.0,
                1.0 / 10.0,
                1.0 / 7.0,
                1.0 / 7.0,
            ],
            CompositionKind::Cf3 => &[1.0 / 4.0, 1.0 / 10.0, 2.0, 1.0, 2.0, 5.0],
            CompositionKind::Cf4 => &[
                4.0,
                1.0,
                4.0,
                1.0,
                1.0 / 10.0,
                1.0 / 5.0,
                1.0 / 10.0,
                1.0 / 40.0,
            ],
        }
    }

    /// Whether the composition uses rotation matrices from a data file (CF3,
    /// CF4) rather than identities (CF1, CF2).
    pub fn rotated(self) -> bool {
        matches!(self, CompositionKind::Cf3 | CompositionKind::Cf4)
    }
}

/// A composition function of a given dimension, with its optima, matrices and
/// normalisers `gmax_i` precomputed; evaluating it allocates nothing for
/// `D <= 32`.
#[derive(Debug, Clone)]
pub struct Composition {
    kind: CompositionKind,
    dim: usize,
    /// `o_i`, row-major `n x D`.
    optima: Vec<f64>,
    /// `M_i`, `n` row-major `D x D` blocks; `None` for identities.
    matrices: Option<Vec<f64>>,
    /// `gmax_i`.
    gmax: Vec<f64>,
    /// `2 D sigma_i^2`.
    weight_scale: Vec<f64>,
}

/// Scratch length kept on the stack in [`Composition::evaluate`].
const STACK_DIM: usize = 32;

impl Composition {
    /// The composition `kind` in `dim` dimensions with optima `optima` (`n`
    /// rows of length `dim`) and, for CF3 and CF4, the matrices `matrices`
    /// (`n` matrices, each `dim * dim` numbers row-major, `M_i[j][k]` at
    /// `j * dim + k`). CF1 and CF2 take `None` (identity matrices).
    pub fn new(
        kind: CompositionKind,
        dim: usize,
        optima: &[Vec<f64>],
        matrices: Option<&[Vec<f64>]>,
    ) -> Result<Self> {
        let n = kind.n_components();
        if dim == 0 {
            return Err(Error::input("a composition function needs dimension >= 1"));
        }
        if optima.len() != n {
            return Err(Error::input(format!(
                "CF{} needs {n} optima, one per component, but {} were given",
                kind.index(),
                optima.len()
            )));
        }
        let mut flat_optima = Vec::with_capacity(n * dim);
        for (i, o) in optima.iter().enumerate() {
            if o.len() != dim {
                return Err(Error::input(format!(
                    "optimum {i} of CF{} has {} coordinates; the dimension is {dim}",
                    kind.index(),
                    o.len()
                )));
            }
            crate::error::check_finite(&format!("optimum {i}"), o)?;
            flat_optima.extend_from_slice(o);
        }
        let flat_matrices = match (kind.rotated(), matrices) {
            (true, None) => {
                return Err(Error::input(format!(
                    "CF{} needs {n} rotation matrices",
                    kind.index()
                )));
            }
            (false, Some(_)) => {
                return Err(Error::input(format!(
                    "CF{} uses identity matrices; give no matrices",
                    kind.index()
                )));
            }
            (false, None) => None,
            (true, Some(ms)) => {
                if ms.len() != n {
                    return Err(Error::input(format!(
                        "CF{} needs {n} matrices, one per component, but {} were given",
                        kind.index(),
                        ms.len()
                    )));
                }
                let mut flat = Vec::with_capacity(n * dim * dim);
                for (i, m) in ms.iter().enumerate() {
                    if m.len() != dim * dim {
                        return Err(Error::input(format!(
                            "matrix {i} of CF{} has {} entries; a {dim} x {dim} matrix has {}",
                            kind.index(),
                            m.len(),
                            dim * dim
                        )));
                    }
                    crate::error::check_finite(&format!("matrix {i}"), m)?;
                    flat.extend_from_slice(m);
                }
                Some(flat)
            }
        };
        let d = dim as f64;
        let weight_scale = kind.sigmas().iter().map(|s| 2.0 * d * s * s).collect();
        let mut c = Composition {
            kind,
            dim,
            optima: flat_optima,
            matrices: flat_matrices,
            gmax: Vec::new(),
            weight_scale,
        };
        // gmax_i = g_i(((5, ..., 5) / lambda_i) M_i), no shift.
        let mut gmax = Vec::with_capacity(n);
        let mut t = vec![0.0; dim];
        let mut z = vec![0.0; dim];
        for (i, (&g, &lambda)) in kind.components().iter().zip(kind.lambdas()).enumerate() {
            t.iter_mut().for_each(|v| *v = 5.0 / lambda);
            c.rotate(i, &t, &mut z);
            let value = g.evaluate(&z);
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::numerical(format!(
                    "the normaliser gmax of component {i} of CF{} is {value}; it must be a \
                     positive finite number (check the rotation matrices)",
                    kind.index()
                )));
            }
            gmax.push(value);
        }
        c.gmax = gmax;
        Ok(c)
    }

    /// Which composition this is.
    pub fn kind(&self) -> CompositionKind {
        self.kind
    }

    /// The dimension `D`.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The optima `o_i` (the global maximisers, all of value 0).
    pub fn optima(&self) -> Vec<Vec<f64>> {
        self.optima.chunks(self.dim).map(<[f64]>::to_vec).collect()
    }

    /// The normalisers `gmax_i`.
    pub fn gmax(&self) -> &[f64] {
        &self.gmax
    }

    /// `z = t M_i` (or `z = t` for identity matrices).
    #[inline]
    fn rotate(&self, i: usize, t: &[f64], z: &mut [f64]) {
        match &self.matrices {
            None => z.copy_from_slice(t),
            Some(ms) => {
                let d = self.dim;
                let m = &ms[i * d * d..(i + 1) * d * d];
                z.iter_mut().for_each(|v| *v = 0.0);
                for (j, &tj) in t.iter().enumerate() {
                    let row = &m[j * d..(j + 1) * d];
                    for (zk, &mjk) in z.iter_mut().zip(row) {
                        *zk += tj * mjk;
                    }
                }
            }
        }
    }

    /// The normalised weights `w_i` at `x` (step 1 of the module docs), written
    /// into `w[..n]`.
    fn weights_into(&self, x: &[f64], w: &mut [f64]) {
        let n = self.kind.n_components();
        let d = self.dim;
        let mut wmax = f64::NEG_INFINITY;
        let mut imax = 0;
        let rows = self.optima.chunks_exact(d).zip(&self.weight_scale);
        for (i, (wi, (o, &scale))) in w[..n].iter_mut().zip(rows).enumerate() {
            let mut sq = 0.0;
            for (a, b) in x.iter().zip(o) {
                let diff = a - b;
                sq += diff * diff;
            }
            *wi = (-sq / scale).exp();
            if i == 0 || *wi > wmax {
                wmax = *wi;
                imax = i;
            }
        }
        let damp = 1.0 - wmax.powi(10);
        let mut sum = 0.0;
        for (i, wi) in w[..n].iter_mut().enumerate() {
            if i != imax {
                *wi *= damp;
            }
            sum += *wi;
        }
        if sum == 0.0 || !sum.is_finite() {
            w[..n].iter_mut().for_each(|wi| *wi = 1.0 / n as f64);
        } else {
            w[..n].iter_mut().for_each(|wi| *wi /= sum);
        }
    }

    /// The normalised weights `w_i` at `x` (step 1 of the module docs); `x`
    /// must have length `D` (else an error).
    pub fn weights(&self, x: &[f64]) -> Result<Vec<f64>> {
        if x.len() != self.dim {
            return Err(Error::input(format!(
                "the point has {} coordinates; the dimension is {}",
                x.len(),
                self.dim
            )));
        }
        let mut w = [0.0; MAX_COMPONENTS];
        self.weights_into(x, &mut w);
        Ok(w[..self.kind.n_components()].to_vec())
    }

    /// The reward `CF(x) = -sum_i w_i 2000 g_i(z_i) / gmax_i` (module docs);
    /// NaN if `x` does not have length `D`. No clamping is done here.
    pub fn evaluate(&self, x: &[f64]) -> f64 {
        if x.len() != self.dim {
            return f64::NAN;
        }
        if self.dim <= STACK_DIM {
            let mut t = [0.0; STACK_DIM];
            let mut z = [0.0; STACK_DIM];
            self.evaluate_with(x, &mut t[..self.dim], &mut z[..self.dim])
        } else {
            let mut t = vec![0.0; self.dim];
            let mut z = vec![0.0; self.dim];
            self.evaluate_with(x, &mut t, &mut z)
        }
    }

    fn evaluate_with(&self, x: &[f64], t: &mut [f64], z: &mut [f64]) -> f64 {
        let d = self.dim;
        let mut w = [0.0; MAX_COMPONENTS];
        self.weights_into(x, &mut w);
        let mut acc = 0.0;
        for (i, (&g, &lambda)) in self
            .kind
            .components()
            .iter()
            .zip(self.kind.lambdas())
            .enumerate()
        {
            if w[i] == 0.0 {
                // Exactly no contribution (g is finite for finite z).
                continue;
            }
            let o = &self.optima[i * d..(i + 1) * d];
            for ((tj, &xj), &oj) in t.iter_mut().zip(x).zip(o) {
                *tj = (xj - oj) / lambda;
            }
            self.rotate(i, t, z);
            acc += w[i] * (COMPOSITION_C * g.evaluate(z) / self.gmax[i]);
        }
        -acc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_vanish_at_zero() {
        for d in 1..=5 {
            let z = vec![0.0; d];
            for c in [Sphere, Rastrigin, Griewank, Weierstrass, Ef8f2] {
                let v = c.evaluate(&z);
                assert!(v.abs() < 1e-14, "{c:?} in {d}-D: {v}");
            }
        }
        assert_eq!(weierstrass(&[0.0, 0.0, 0.0]), 0.0);
        assert_eq!(ef8f2(&[]), 0.0);
    }

    #[test]
    fn component_values() {
        // Hand computations.
        assert_eq!(sphere(&[1.0, 2.0]), 5.0);
        assert!((rastrigin(&[0.5]) - (0.25 + 10.0 + 10.0)).abs() < 1e-12);
        let g = griewank(&[1.0, 2.0]);
        let expected = 1.0 + 5.0 / 4000.0 - 1f64.cos() * (2.0 / 2f64.sqrt()).cos();
        assert!((g - expected).abs() < 1e-15);
        // EF8F2 at z = (0, -1): pairs (1, 0) and (0, 1).
        let f = |s: f64| 1.0 + s * s / 4000.0 - s.cos();
        let expected = f(100.0) + f(100.0 + 1.0);
        assert!((ef8f2(&[0.0, -1.0]) - expected).abs() < 1e-12);
        // Weierstrass is non-negative.
        for i in 0..100 {
            let v = weierstrass(&[f64::from(i) * 0.0137 - 0.6]);
            assert!(v >= -1e-12, "{v}");
        }
    }

    #[test]
    fn exact_reduction_matches_the_direct_formula() {
        // The direct formula loses up to ~1e-6 |u| radians in the k = 20 term,
        // weighted by 0.5^20: agreement to 1e-11 |u| per coordinate.
        let mut worst: f64 = 0.0;
        for i in 0..2000 {
            let v = -60.0 + 0.0617 * f64::from(i) + 1e-7 * f64::from(i % 7);
            let d = (weierstrass(&[v]) - weierstrass_direct(&[v])).abs();
            worst = worst.max(d / (v + 0.5).abs().max(1.0));
        }
        assert!(worst < 1e-11, "{worst}");
        // Small, tiny, integer and special arguments.
        for v in [
            -0.5,
            0.0,
            1e-30 - 0.5,
            1e-20,
            0.25,
            3.0,
            -7.5,
            2.0f64.powi(60),
        ] {
            let a = weierstrass(&[v]);
            let b = weierstrass_direct(&[v]);
            assert!((a - b).abs() < 1e-9 * (v.abs() + 1.0), "{v}: {a} vs {b}");
        }
        assert!(weierstrass(&[f64::NAN]).is_nan());
        assert!((weierstrass_offset() + 2.0 - 0.5f64.powi(20)).abs() < 1e-15);
        // An integer u: every cosine is 1, so each coordinate gives 2 (2 - 2^-20).
        let two = 2.0 * (2.0 - 0.5f64.powi(20));
        assert!((weierstrass(&[0.5]) - two).abs() < 1e-15);
    }

    fn identity(d: usize) -> Vec<f64> {
        let mut m = vec![0.0; d * d];
        for i in 0..d {
            m[i * d + i] = 1.0;
        }
        m
    }

    /// A rotation by `angle` in the plane of the first two coordinates.
    fn givens(d: usize, angle: f64) -> Vec<f64> {
        let mut m = identity(d);
        let (s, c) = angle.sin_cos();
        m[0] = c;
        m[1] = -s;
        m[d] = s;
        m[d + 1] = c;
        m
    }

    fn some_optima(n: usize, d: usize) -> Vec<Vec<f64>> {
        (0..n)
            .map(|i| {
                (0..d)
                    .map(|j| -4.0 + 1.1 * i as f64 + 0.3 * j as f64)
                    .collect()
            })
            .collect()
    }

    #[test]
    fn optima_are_zeros_and_weights_are_normalised() {
        for kind in [
            CompositionKind::Cf1,
            CompositionKind::Cf2,
            CompositionKind::Cf3,
            CompositionKind::Cf4,
        ] {
            let n = kind.n_components();
            let d = 3;
            // (Identities would make gmax of Weierstrass with lambda = 1 zero.)
            let ms: Vec<Vec<f64>> = (0..n).map(|i| givens(d, 0.3 + 0.1 * i as f64)).collect();
            let optima = some_optima(n, d);
            let c = Composition::new(kind, d, &optima, kind.rotated().then_some(ms.as_slice()))
                .unwrap();
            for o in c.optima() {
                assert_eq!(c.evaluate(&o), 0.0);
            }
            let w = c.weights(&[0.1, 0.2, 0.3]).unwrap();
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
            // Far away every weight underflows: uniform weights.
            let w = c.weights(&[1e200, 0.0, 0.0]).unwrap();
            assert!(w.iter().all(|&v| v == 1.0 / n as f64));
            assert!(c.evaluate(&[0.1, 0.2, 0.3]) < 0.0);
            assert!(c.evaluate(&[0.1]).is_nan());
        }
    }

    #[test]
    fn rotated_composition_by_hand() {
        // CF3 in 2-D with Givens rotations, against a direct transcription of
        // the definition.
        let d = 2;
        let n = 6;
        let ms: Vec<Vec<f64>> = (0..n).map(|i| givens(d, 0.2 * i as f64 + 0.1)).collect();
        let c = Composition::new(CompositionKind::Cf3, d, &some_optima(n, d), Some(&ms)).unwrap();
        let x = [0.7, -1.3];
        let w = c.weights(&x).unwrap();
        let times = |t: &[f64], m: &[f64]| -> Vec<f64> {
            (0..d)
                .map(|k| (0..d).map(|j| t[j] * m[j * d + k]).sum())
                .collect()
        };
        let mut expected = 0.0;
        for i in 0..n {
            let lambda = CompositionKind::Cf3.lambdas()[i];
            let g = CompositionKind::Cf3.components()[i];
            let o = &c.optima()[i];
            let t: Vec<f64> = x.iter().zip(o).map(|(a, b)| (a - b) / lambda).collect();
            let gmax = g.evaluate(&times(&[5.0 / lambda, 5.0 / lambda], &ms[i]));
            assert!((gmax - c.gmax()[i]).abs() <= 1e-12 * gmax);
            expected -= w[i] * 2000.0 * g.evaluate(&times(&t, &ms[i])) / gmax;
        }
        let v = c.evaluate(&x);
        assert!(
            (v - expected).abs() < 1e-12 * expected.abs(),
            "{v} vs {expected}"
        );
        // Weights by hand: the largest undamped, the others times 1 - wmax^10.
        let raw: Vec<f64> = (0..n)
            .map(|i| {
                let o = &c.optima()[i];
                let sigma = CompositionKind::Cf3.sigmas()[i];
                let sq: f64 = x.iter().zip(o).map(|(a, b)| (a - b) * (a - b)).sum();
                (-sq / (2.0 * d as f64 * sigma * sigma)).exp()
            })
            .collect();
        let imax = (0..n).fold(0, |b, i| if raw[i] > raw[b] { i } else { b });
        let wmax = raw[imax];
        let damped: Vec<f64> = (0..n)
            .map(|i| {
                if i == imax {
                    raw[i]
                } else {
                    raw[i] * (1.0 - wmax.powi(10))
                }
            })
            .collect();
        let total: f64 = damped.iter().sum();
        for i in 0..n {
            assert!((w[i] - damped[i] / total).abs() < 1e-15);
        }
    }

    #[test]
    fn bad_shapes_are_errors() {
        let k = CompositionKind::Cf1;
        assert!(Composition::new(k, 2, &some_optima(5, 2), None).is_err());
        assert!(Composition::new(k, 2, &some_optima(6, 3), None).is_err());
        assert!(Composition::new(k, 0, &some_optima(6, 0), None).is_err());
        let ms: Vec<Vec<f64>> = (0..6).map(|_| identity(2)).collect();
        assert!(Composition::new(k, 2, &some_optima(6, 2), Some(&ms)).is_err());
        assert!(Composition::new(CompositionKind::Cf3, 2, &some_optima(6, 2), None).is_err());
        let mut bad = some_optima(6, 2);
        bad[2][1] = f64::NAN;
        assert!(Composition::new(k, 2, &bad, None).is_err());
        // A zero matrix makes gmax 0 for Griewank and sphere: a clear error.
        let zeros: Vec<Vec<f64>> = (0..6).map(|_| vec![0.0; 4]).collect();
        let e = Composition::new(CompositionKind::Cf3, 2, &some_optima(6, 2), Some(&zeros));
        assert!(matches!(e, Err(Error::Numerical(_))));
    }

    #[test]
    fn ties_keep_only_the_first_largest_weight() {
        // Two identical optima: both weights equal; only the first is undamped.
        let mut optima = some_optima(6, 2);
        optima[1] = optima[0].clone();
        let c = Composition::new(CompositionKind::Cf1, 2, &optima, None).unwrap();
        let x = [optima[0][0] + 0.3, optima[0][1]];
        let w = c.weights(&x).unwrap();
        assert!(w[0] > w[1]);
    }
}
