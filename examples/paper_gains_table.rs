//! Prints the markdown tables of `docs/paper-gains.md`: the paper's gains on every shipped
//! 3-vehicle topology, as the toolkit computes them.
//!
//! ```text
//! cargo run --release --example paper_gains_table
//! ```

use std::path::PathBuf;

use uuvlmi::{
    theorem1::{self, WeightFormulation, WeightSearchSettings},
    theorem2::{self, MaxDelayOptions},
    tracking_exact_margin, Gains, Graph,
};

/// The shipped topologies, in the order of `docs/topologies.md`.
const TOPOLOGIES: [&str; 8] =
    ["path-end", "path-middle", "path-ends", "path-end-middle", "path-all", "triangle-one", "triangle-two", "triangle-all"];

fn main() -> anyhow::Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples");
    let printed = Gains::from_path(root.join("gains/paper-example1.json"))?;
    let pd = Gains::from_path(root.join("gains/paper-example1-pd.json"))?;
    let (k1, k2, k3) = printed.theorem1_weights().expect("Example 1 gives k1, k2, k3");
    let interval = theorem1::negative_interval(printed.kp, printed.kv, k1, k2, k3);

    println!("### Theorem 1, Example 1's printed gains (Kp = {}, Kv = {}, k1 = {k1}, k2 = {k2}, k3 = {k3})\n", printed.kp, printed.kv);
    match interval {
        Some((lo, hi)) => println!("These gains satisfy S(λ) ≺ 0 exactly for λ in ({lo:.6}, {hi:.6}).\n"),
        None => println!("These gains satisfy S(λ) ≺ 0 for no λ > 0.\n"),
    }
    println!("| topology | spec(H) | −λ_min(P) | λ_max(PE+EᵀP), 2n×2n | λ_max, reduction | certified |");
    println!("|---|---|---|---|---|---|");
    for name in TOPOLOGIES {
        let g = Graph::from_path(root.join(format!("graphs/{name}.json")))?;
        let r = theorem1::check(&g, &printed)?;
        let ev = theorem1::evaluate(&g, printed.kp, printed.kv, &theorem1::lyapunov_weight(k1, k2, k3));
        let spec = spectrum(&g);
        println!(
            "| {name} | {spec} | {:.6} | {:.6} | {:.6} | {} |",
            r.conditions[0].max_eig,
            r.conditions[1].max_eig,
            ev.reduced_lyapunov_max_eig(),
            yes_no(r.certified)
        );
    }

    println!("\n### Theorem 1, Example 1's Kp = {}, Kv = {} with k1, k2, k3 searched\n", pd.kp, pd.kv);
    println!(
        "P0 = [[k3, k2], [k2, k1]] normalized by P0 ⪯ I, maximizing the common margin t; required margin {:e}.\n",
        theorem1::DEFAULT_MIN_MARGIN
    );
    println!("| topology | k1 | k2 | k3 | margin t (reduction) | margin t (full 2n×2n) | −λ_min(P) | λ_max(PE+EᵀP) | certified |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for name in TOPOLOGIES {
        let g = Graph::from_path(root.join(format!("graphs/{name}.json")))?;
        let r = theorem1::check(&g, &pd)?;
        let full = theorem1::search_weights(
            &g,
            pd.kp,
            pd.kv,
            &WeightSearchSettings { formulation: WeightFormulation::Full, ..Default::default() },
        )?;
        let c = &r.certificate;
        println!(
            "| {name} | {:.6} | {:.6} | {:.6} | {:.6} | {:.6} | {:.6} | {:.6} | {} |",
            c.scalar("k1").unwrap(),
            c.scalar("k2").unwrap(),
            c.scalar("k3").unwrap(),
            c.scalar("margin").unwrap_or(f64::NAN),
            full.margin.unwrap_or(f64::NAN),
            r.conditions[0].max_eig,
            r.conditions[1].max_eig,
            yes_no(r.certified)
        );
    }
    let ex2 = Gains::from_path(root.join("gains/paper-example2.json"))?;
    let tau = 0.1;
    println!(
        "\n### Theorem 2, Example 2's gains (Kp = {}, Kv = {}, r = {}, ρ1 = {}, ρ2 = {}) at τ = {tau}, sup‖φ‖² = {}\n",
        ex2.kp,
        ex2.kv,
        ex2.r.unwrap_or(f64::NAN),
        ex2.rho1.unwrap_or(f64::NAN),
        ex2.rho2.unwrap_or(f64::NAN),
        ex2.phi_sq_max_or_default()
    );
    println!("Largest eigenvalue of each condition at the best (P', Q) the SDP finds for the given r, ρ (negative = satisfied); τ* = largest delay C1–C2 certify for this Kp, Kv (one SDP, any P', Q, r); exact = the loop's exact delay margin (W̃ = 0).\n");
    println!("| topology | P' > 0 | Q > 0 | C1 | C2 | C3 | certified at τ = {tau} | τ* (Theorem 2) | exact margin | τ* / exact |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for name in TOPOLOGIES {
        let g = Graph::from_path(root.join(format!("graphs/{name}.json")))?;
        let r = theorem2::check(&g, &ex2, tau)?;
        let eig = |key: &str| r.conditions.iter().find(|c| c.name == key).map_or(f64::NAN, |c| c.max_eig);
        let best = theorem2::max_delay(&g, ex2.kp, ex2.kv, ex2.phi_sq_max_or_default(), &MaxDelayOptions::default())?;
        let exact = tracking_exact_margin(&g, ex2.kp, ex2.kv)?.max_tau();
        let star = best.tau.map_or("none".to_string(), |t| format!("{t:.6}"));
        let ex = exact.map_or("none".to_string(), |t| format!("{t:.6}"));
        let ratio = match (best.tau, exact) {
            (Some(a), Some(b)) => format!("{:.4}", a / b),
            _ => "—".into(),
        };
        println!(
            "| {name} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {:.4e} | {} | {star} | {ex} | {ratio} |",
            eig("P' > 0"),
            eig("Q > 0"),
            eig("C1"),
            eig("C2"),
            eig("C3"),
            yes_no(r.certified)
        );
    }
    Ok(())
}

fn spectrum(g: &Graph) -> String {
    let mut eig: Vec<f64> = nalgebra::SymmetricEigen::new(g.h()).eigenvalues.iter().copied().collect();
    eig.sort_by(f64::total_cmp);
    format!("{{{}}}", eig.iter().map(|l| format!("{l:.4}")).collect::<Vec<_>>().join(", "))
}

fn yes_no(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "**no**"
    }
}
