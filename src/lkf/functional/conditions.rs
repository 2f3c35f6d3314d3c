//! The functional's LMIs (module docs of `lkf::functional`): the Legendre selectors and the
//! order-`N` conditions at a delay, as one problem or added to another.

use super::*;

/// The coefficients `c_j` of `Ê_k ζ = y(t) − (−1)^k y(t−h) + Σ_j c_j Ω_j`:
/// `c_j = −2(2j+1)` for `j < k` with `k − j` odd (module docs).
pub(crate) fn legendre_derivative_coefficients(k: usize) -> Vec<(usize, f64)> {
    (0..k).filter(|j| (k - j) % 2 == 1).map(|j| (j, -2.0 * (2 * j + 1) as f64)).collect()
}

/// The selector matrices of the order-`N` LMI at delay `h` (module docs), on
/// `ζ = [x; y(t−h); Ω_0; …; Ω_{N−1}]` (`n + (N+1)m` entries; `y = x`, `m = n` for
/// [`LkfSystem::full`]).
pub(crate) struct Selectors {
    /// `G`: `(n+Nm) × dim ζ`, `Gζ = z`.
    pub g: SparseMatrix,
    /// `F`: `(n+Nm) × dim ζ`, `Fζ = ż`.
    pub f: SparseMatrix,
    /// `F_0 = [A, B_d, 0, …]`: `ẋ = F_0 ζ`.
    pub f0: SparseMatrix,
    /// `C F_0`: `ẏ`.
    pub f0_y: SparseMatrix,
    /// `Ê_0, …, Ê_N`, each `m × dim ζ`.
    pub e_hat: Vec<SparseMatrix>,
    /// `y(t) = [C, 0, …] ζ`.
    pub e_y: SparseMatrix,
    /// `y(t−h)`.
    pub e_h: SparseMatrix,
}

impl Selectors {
    /// The selectors of `system` at order `order` (`N`) and delay `h`.
    pub(crate) fn new(system: &LkfSystem, order: usize, h: f64) -> Selectors {
        let (n, m) = (system.dim(), system.delayed_dim());
        let cols = n + (order + 1) * m;
        let omega = |j: usize| n + m + j * m;
        let id = DMatrix::<f64>::identity(m, m);
        let e_y = place(m, cols, &[(0, 0, &system.c)]);
        let e_h = place(m, cols, &[(0, n, &id)]);
        let f0 = place(n, cols, &[(0, 0, &system.a), (0, n, &system.bd)]);
        let (ca, cb) = (&system.c * &system.a, &system.c * &system.bd);
        let f0_y = place(m, cols, &[(0, 0, &ca), (0, n, &cb)]);
        let e_hat: Vec<SparseMatrix> = (0..=order)
            .map(|k| {
                let sign = if k % 2 == 0 { -1.0 } else { 1.0 };
                let scaled: Vec<(usize, DMatrix<f64>)> =
                    legendre_derivative_coefficients(k).into_iter().map(|(j, c)| (omega(j), &id * c)).collect();
                let signed = &id * sign;
                let mut blocks = vec![(0, 0, &system.c), (0, n, &signed)];
                blocks.extend(scaled.iter().map(|(c0, b)| (0, *c0, b)));
                place(m, cols, &blocks)
            })
            .collect();
        let nz = n + order * m;
        let id_n = DMatrix::<f64>::identity(n, n);
        let id_h = &id * h;
        let mut g_blocks = vec![(0, 0, &id_n)];
        g_blocks.extend((0..order).map(|k| (n + k * m, omega(k), &id_h)));
        let g = place(nz, cols, &g_blocks);
        // F stacks F_0 and Ê_0 … Ê_{N−1}.
        let mut f_t: Vec<(usize, usize, f64)> = f0.iter().collect();
        for (k, e) in e_hat.iter().take(order).enumerate() {
            f_t.extend(e.iter().map(|(i, j, v)| (n + k * m + i, j, v)));
        }
        let f = SparseMatrix::from_triplets(nz, cols, f_t);
        Selectors { g, f, f0, f0_y, e_hat, e_y, e_h }
    }
}

/// The order-`N` LMI at delay `h` with margin `ε` (module docs): constraints in the order
/// derivative, positivity, S, R; feasibility objective.
pub(super) fn bessel_legendre_problem(
    system: &LkfSystem,
    order: usize,
    h: f64,
    margin: f64,
) -> Result<(Problem, BesselLegendreVars), LkfError> {
    let mut pb = Problem::new();
    let vars = add_bessel_legendre(&mut pb, system, order, h, margin, "")?;
    Ok((pb, vars))
}

/// Adds the order-`N` LMI at delay `h` to `pb` with new unknowns `P`, `S`, `R` (names and
/// constraint names suffixed by `tag`, so several functionals can share one problem, e.g. one per
/// mode of a switched system).
pub(crate) fn add_bessel_legendre(
    pb: &mut Problem,
    system: &LkfSystem,
    order: usize,
    h: f64,
    margin: f64,
    tag: &str,
) -> Result<BesselLegendreVars, LkfError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(LkfError::InvalidDelay(h));
    }
    if !(margin.is_finite() && margin > 0.0) {
        return Err(LkfError::InvalidMargin(margin));
    }
    let (n, m) = (system.dim(), system.delayed_dim());
    let sel = Selectors::new(system, order, h);
    let nz = n + order * m;
    let p = pb.symmetric(&format!("P{tag}"), nz);
    let s = pb.symmetric(&format!("S{tag}"), m);
    let r = pb.symmetric(&format!("R{tag}"), m);
    let (pe, se, re) = (p.expr(), s.expr(), r.expr());

    // Φ_N(h) = He(Gᵀ P F) + e_yᵀ S e_y − e_hᵀ S e_h + h² (CF_0)ᵀ R (CF_0) − Σ (2k+1) Ê_kᵀ R Ê_k.
    let mut phi = pe.sandwich(sel.g.transpose(), &sel.f)?.he()?;
    phi = phi.add(&se.congruence(&sel.e_y)?)?;
    phi = phi.sub(&se.congruence(&sel.e_h)?)?;
    phi = phi.add(&re.congruence(&sel.f0_y)?.scale(h * h))?;
    for (k, e) in sel.e_hat.iter().enumerate() {
        phi = phi.sub(&re.congruence(e)?.scale((2 * k + 1) as f64))?;
    }
    pb.negative_definite(&format!("dV/dt{tag}"), phi, margin)?;

    // P + diag(0_n, S, 3S, …, (2N−1)S)/h.
    let mut pos = pe.clone();
    let id = DMatrix::<f64>::identity(m, m);
    for k in 0..order {
        let sel_k = place(m, nz, &[(0, n + k * m, &id)]);
        pos = pos.add(&se.congruence(&sel_k)?.scale((2 * k + 1) as f64 / h))?;
    }
    pb.positive_definite(&format!("V>0{tag}"), pos, margin)?;
    pb.positive_definite(&format!("S{tag}"), se, margin)?;
    pb.positive_definite(&format!("R{tag}"), re, margin)?;
    Ok(BesselLegendreVars { p, s, r })
}
