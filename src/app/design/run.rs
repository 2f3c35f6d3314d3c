//! The design itself: search, complete the gains file, re-check it, report its bounds and notes.

use super::*;

/// Designs gains (module docs); `progress` receives the search's events.
pub fn design(request: &DesignRequest, progress: &(dyn Fn(Progress) + Sync)) -> Result<DesignOutcome, AppError> {
    let _export = crate::app::export::export_scope(request.export_sdpa.as_deref(), &format!("design-{}", request.criterion.name()))?;
    let found = search(request, progress)?;
    let mut notes: Vec<String> = request.objective_note.iter().chain(&request.box_note).cloned().collect();
    if found.at_box_boundary {
        let b = &request.search.bounds;
        notes.push(format!(
            "the best gains lie on the boundary of the search box (Kp in [{}, {}], Kv in [{}, {}]): a larger box may do better (--kp-range, --kv-range)",
            b.kp.0, b.kp.1, b.kv.0, b.kv.1
        ));
    }
    let criterion = request.criterion.as_ref();
    let designed: Option<Designed> = match found.best.value {
        Some(_) => Some(criterion.complete(&request.graph, found.best.kp, found.best.kv, request)?),
        None => None,
    };
    let mut criterion_best = None;
    match (&designed, &found.report.constraints) {
        (None, Some(constraints)) => {
            let best = delay_search(request, progress)?;
            let best = CriterionBest {
                tau_star: best.best.value,
                kp: best.best.value.map(|_| best.best.kp),
                kv: best.best.value.map(|_| best.best.kv),
                evaluations: best.evaluations,
                untried_grid_points: best.report.screened.as_ref().map_or(0, |r| r.untried_grid_points),
            };
            notes.extend(unmet_constraints(request, constraints, &best, found.evaluations));
            criterion_best = Some(best);
        }
        _ => notes.push(criterion.conclusion(designed.as_ref(), request.tau, found.evaluations)),
    }
    if let Some(r) = found.report.screened.as_ref().filter(|r| r.untried_grid_points > 0 && designed.is_none()) {
        notes.push(format!(
            "{} grid points were not tried: when no point certifies, the tries stop after {} (largest exact margin first), so \
             'nothing certified' is about the points tried",
            r.untried_grid_points, r.max_grid_tries
        ));
    }
    let mut bounds = match &designed {
        Some(d) => margin::compute(&request.methods, &request.graph, &d.gains, request.bounds_order)?,
        None => Bounds::default(),
    };
    // The designed τ* is a certificate of every delay up to it: held against the exact margin
    // like the bounds' own rows (a τ* above it is said, not printed as a fact beside it).
    // (Theorem 1's value is a margin t, not a delay: it has no bound method.)
    if let Some(t) = designed.as_ref().filter(|_| criterion.bound_method().is_some()).map(|d| d.value) {
        let name = format!("the designed gains' {} tau*", criterion.name());
        bounds.contradictions.extend(margin::certificates_above_margin(bounds.max_tau.exact, [(name, t)]));
    }
    let performance = match (&designed, request.objective) {
        (Some(d), DesignObjective::L2 | DesignObjective::Decay) => {
            let outcome =
                performance(&PerformanceRequest::new(request.graph.clone(), d.gains.clone(), request.tau, request.effort_weight, None)?)?;
            notes.push(constraint_note(request, d.value));
            Some(outcome)
        }
        _ => None,
    };
    if let Some(note) = designed.as_ref().and_then(|d| stiffness_note(&d.gains)) {
        notes.push(note);
    }
    let validation = match (&designed, request.validate) {
        (Some(d), true) => 'validation: {
            let (law, mut estimator) = criterion.simulated_loop();
            if estimator == sim::Estimator::Adaptive && law == sim::Law::Theorem2 && d.gains.r.is_none() {
                // Gains without the update law's r (Theorem 2 certifies no delay for them): the
                // nominal loop the criterion covers, with the target acceleration known.
                estimator = sim::Estimator::Known;
                notes.push("validation: the gains have no update law (r), so the nominal loop was simulated (estimator known)".into());
            }
            let scenario = match sim::validate_with(&request.graph, &d.gains, law, request.tau, estimator) {
                Ok(scenario) => scenario,
                Err(e) => {
                    // The design stands; only its simulation could not run.
                    notes.push(format!("validation: not simulated: {e}"));
                    break 'validation None;
                }
            };
            let measured = performance.as_ref().filter(|p| p.stable).map(|p| measured::measure(&request.graph, p));
            let performance = match measured {
                Some(Err(e)) => {
                    notes.push(format!("validation: the nominal loop's performance was not measured: {e}"));
                    None
                }
                other => other.and_then(Result::ok),
            };
            Some(Validation { scenario, performance })
        }
        _ => None,
    };
    Ok(DesignOutcome {
        graph: None,
        n: request.graph.n(),
        objective: request.objective,
        performance,
        criterion: criterion.name(),
        tau: request.tau,
        certified: designed.as_ref().is_some_and(|d| d.certified),
        value: designed.as_ref().map(|d| d.value),
        tau_star: designed.as_ref().filter(|_| request.tau > 0.0).map(|d| d.value),
        value_name: criterion.value_name(),
        criterion_best,
        gains: designed.as_ref().map(|d| d.gains.clone()),
        bounds,
        certificate: designed.map(|d| d.certificate),
        search: found.report,
        validation,
        notes,
    })
}

/// The notes of a performance design whose search accepted no point: which constraint failed
/// (the exact margin everywhere, or the criterion's certificate at k τ where the margin held),
/// then the NOT CERTIFIED conclusion with the best the criterion reaches in the box.
pub(super) fn unmet_constraints(request: &DesignRequest, c: &ConstraintReport, best: &CriterionBest, evaluations: usize) -> Vec<String> {
    let label = request.criterion.label();
    let (k, objective) = (request.delay_factor, request.objective.name());
    let tau = request.tau;
    let tau_text = crate::report::number(tau);
    let why = if c.keeps_margin == 0 {
        format!(
            "no gains in the box keep the exact delay margin >= {k} x tau = {} s (the {objective} objective's constraint; \
             {evaluations} points evaluated): a larger box, a smaller --delay-factor, or --objective delay (the largest certified delay)",
            crate::report::number(c.exact_margin_at_least)
        )
    } else if c.criterion_checks == 0 {
        format!(
            "{} of the {evaluations} points evaluated keep the exact delay margin >= {k} x tau = {} s, but the {objective} objective \
             has a value at none of them (a gain or rate floating point does not resolve, e.g. with Kp near 0), so {label} was \
             checked at none",
            c.keeps_margin,
            crate::report::number(c.exact_margin_at_least)
        )
    } else {
        format!(
            "{} of the {evaluations} points evaluated keep the exact delay margin >= {k} x tau = {} s, but {label} certifies \
             {k} x tau = {} s at none of them (the {objective} objective accepts only gains the criterion certifies up to {k} x tau)",
            c.keeps_margin,
            crate::report::number(c.exact_margin_at_least),
            crate::report::number(c.certified_at)
        )
    };
    let reach = match (best.tau_star, best.kp, best.kv) {
        (Some(t), Some(kp), Some(kv)) => format!(
            "NOT CERTIFIED: no gains in the box meet the {objective} objective's constraints at tau = {tau_text}; the best {label} reaches \
             in the box is tau* = {t:.9} at Kp = {kp:.6}, Kv = {kv:.6} (the --objective delay search, {} evaluations){}",
            best.evaluations,
            match t {
                t if t >= c.certified_at => ": --objective delay designs for it".to_string(),
                t if t >= tau =>
                    format!(": --delay-factor {} or --objective delay certifies tau", ((t / tau * 1e4).floor() / 1e4).max(1.0)),
                _ => String::new(),
            }
        ),
        _ => format!(
            "NOT CERTIFIED: no gains in the box meet the {objective} objective's constraints at tau = {tau_text}, and {label} certifies no \
             delay for any gains the --objective delay search evaluated ({} evaluations)",
            best.evaluations
        ),
    };
    vec![why, reach]
}

/// Says when Theorem 2's ρ1 makes the update law (37) stiff at `simulate`'s default step, and
/// what that means: the file still runs (the simulator integrates that linear part exactly), but
/// the estimate is pulled to zero within 1/ρ1 s, so the law hardly adapts.
pub(super) fn stiffness_note(gains: &Gains) -> Option<String> {
    let rho1 = gains.rho1?;
    let dt = 1e-3;
    (sim::rk4_amplification(num_complex::Complex64::new(-rho1 * dt, 0.0)) > 1.0).then(|| {
        format!(
            "rho1 = {rho1:.4e} (what Theorem 2's C3 needs at tau*) makes the update law stiff: rho1 x dt = {:.1} at simulate's default \
             dt = 1 ms, beyond RK4's stability (2.785 on the real axis); simulate integrates that linear part exactly (exponential integrator), so \
             the gains file runs at the default step, but the leakage pulls the estimate to 0 within 1/rho1 = {:.2e} s: the law \
             hardly adapts (check --criterion adaptive certifies the adaptive loop with a chosen rho1 instead)",
            rho1 * dt,
            1.0 / rho1
        )
    })
}

/// Whether the designed loop's certified delay covers the constraint [0, k τ].
pub(super) fn constraint_note(request: &DesignRequest, certified_delay: f64) -> String {
    let required = request.delay_factor * request.tau;
    if certified_delay >= required {
        format!(
            "delay constraint: certified tau* = {certified_delay:.6} s >= {} x tau = {} s",
            request.delay_factor,
            crate::report::number(required)
        )
    } else {
        format!(
            "delay constraint NOT certified: the exact margin is >= {} s but the certificate reaches tau* = {certified_delay:.6} s \
             (< {} x tau)",
            crate::report::number(required),
            request.delay_factor
        )
    }
}
