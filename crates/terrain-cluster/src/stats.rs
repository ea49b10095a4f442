//! χ² quantiles through statrs (ALGORITHMS.md §6, §7.2).

use statrs::distribution::{ChiSquared, Continuous, ContinuousCDF};

use crate::error::{ClusterError, invalid};

/// The p-quantile of χ² with `dof` degrees of freedom, e.g. χ²_{6,0.95} =
/// 12.5916. Errors if `dof` = 0 or p ∉ (0, 1).
///
/// statrs' `inverse_cdf` stops at a relative 1e-10 or so (χ²_{2,0.95} is off by
/// 1.7e-10); two Newton steps on its cdf (the survival function above the
/// median, where 1 − cdf would cancel) bring it to the scipy value within
/// 1e-14 (tests against `scipy.stats.chi2.ppf`).
pub fn chi2_quantile(dof: usize, p: f64) -> Result<f64, ClusterError> {
    if !(p > 0.0 && p < 1.0) {
        return Err(invalid("confidence", p, "a χ² quantile needs 0 < p < 1"));
    }
    let dist = ChiSquared::new(dof as f64)
        .map_err(|_| invalid("d", dof, "χ² needs at least one degree of freedom"))?;
    let mut x = dist.inverse_cdf(p);
    for _ in 0..2 {
        let f = dist.pdf(x);
        if !(f > 0.0 && f.is_finite()) {
            break;
        }
        let step = if p > 0.5 {
            (dist.sf(x) - (1.0 - p)) / f
        } else {
            (p - dist.cdf(x)) / f
        };
        let next = x + step;
        if !(next > 0.0 && next.is_finite()) {
            break;
        }
        x = next;
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_quantiles() {
        // scipy.stats.chi2.ppf; the full table is in the fixture test.
        assert!((chi2_quantile(6, 0.95).unwrap() - 12.591_587_243_743_977).abs() < 1e-12);
        assert!((chi2_quantile(1, 0.5).unwrap() - 0.454_936_423_119_572).abs() < 1e-13);
        assert!((chi2_quantile(1, 0.975).unwrap() - 5.023_886_187_314_888).abs() < 1e-12);
        // χ²_2 has the closed form −2 ln(1 − p).
        assert!((chi2_quantile(2, 0.95).unwrap() + 2.0 * 0.05f64.ln()).abs() < 1e-13);
        assert!(chi2_quantile(0, 0.5).is_err());
        assert!(chi2_quantile(2, 1.0).is_err());
        assert!(chi2_quantile(2, f64::NAN).is_err());
    }
}
