//! The one bisection of the crate: the largest value that passes a test whose passing set is an
//! interval, every test made by the caller's closure (which records it), bounded by a stopping
//! rule and by [`MAX_BISECTIONS`] steps. Certified delays, decay rates, dwell times and the
//! envelope's delay are all found by it; bracket-finding (growing or shrinking until a pass and a
//! failure are known) is each caller's own, as it depends on what is searched.

/// Bisection steps at most in one search (the tolerance stops it long before: 2⁻¹⁰⁰ relative).
pub(crate) const MAX_BISECTIONS: usize = 100;

/// The ends of a finished bisection: the last value that passed (or the pass end as given,
/// untested) and the last that failed (or the fail end as given).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Bracket {
    pub(crate) pass: f64,
    pub(crate) fail: f64,
}

/// Bisects between `pass` (a point that passed, or a bracket end taken as one) and `fail` (a point
/// that failed, or a bracket end taken as one), on either side of it, until `done(pass, fail)` or
/// [`MAX_BISECTIONS`] steps; `passes` tests a point.
pub(crate) fn bisect_between<E>(
    mut pass: f64,
    mut fail: f64,
    done: impl Fn(f64, f64) -> bool,
    mut passes: impl FnMut(f64) -> Result<bool, E>,
) -> Result<Bracket, E> {
    for _ in 0..MAX_BISECTIONS {
        if done(pass, fail) {
            break;
        }
        let mid = 0.5 * (pass + fail);
        if passes(mid)? {
            pass = mid;
        } else {
            fail = mid;
        }
    }
    Ok(Bracket { pass, fail })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_threshold_from_either_side_and_stops_at_the_cap() {
        let threshold = 0.3;
        let mut tested = Vec::new();
        let b = bisect_between(
            0.0,
            1.0,
            |p, f| f - p <= 1e-9,
            |x: f64| -> Result<bool, ()> {
                tested.push(x);
                Ok(x <= threshold)
            },
        )
        .unwrap();
        assert!(b.pass <= threshold && b.fail > threshold && b.fail - b.pass <= 1e-9);
        assert_eq!(tested.len(), 30); // ⌈log2(1e9)⌉
                                      // A pass end above the fail end (e.g. a dwell time's logarithm) works the same way.
        let b = bisect_between(1.0, 0.0, |p, f| p - f <= 1e-6, |x: f64| -> Result<bool, ()> { Ok(x >= threshold) }).unwrap();
        assert!(b.pass >= threshold && b.fail < threshold);
        // A stopping rule that never holds is cut at MAX_BISECTIONS tests.
        let mut count = 0;
        bisect_between(
            0.0,
            1.0,
            |_, _| false,
            |_| -> Result<bool, ()> {
                count += 1;
                Ok(true)
            },
        )
        .unwrap();
        assert_eq!(count, MAX_BISECTIONS);
        // An error stops it at once.
        assert_eq!(bisect_between(0.0, 1.0, |_, _| false, |_| Err::<bool, _>("solver")), Err("solver"));
    }
}
