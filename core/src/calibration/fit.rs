//! Ordinary least squares for the calibration's small linear models: a few unknowns, a few
//! thousand rows, solved through the SVD (no normal equations: the spring's bases are close to
//! collinear over a short stroke, and the SVD keeps their conditioning rather than squaring it).

use nalgebra::{DMatrix, DVector};

use super::CalibrationError;

/// The solution of one fit and how well it explains the data.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The fitted coefficients, in the order of the columns.
    pub coefficients: Vec<f64>,
    /// Root mean square of the residuals, in the units of the fitted quantity.
    pub rms_residual: f64,
    /// Largest over smallest singular value of the (column-scaled) design matrix: how close the
    /// bases come to explaining each other.
    pub condition: f64,
}

/// Fits `y ≈ Σ c_k x_k` over the `rows` (each row the bases, then y) by least squares.
pub fn least_squares(
    what: &'static str,
    columns: usize,
    rows: &[Vec<f64>],
) -> Result<Solution, CalibrationError> {
    if rows.len() < columns * 3 {
        return Err(CalibrationError::TooFewSamples {
            what,
            got: rows.len(),
            need: columns * 3,
        });
    }
    let a = DMatrix::from_fn(rows.len(), columns, |r, c| rows[r][c]);
    let y = DVector::from_fn(rows.len(), |r, _| rows[r][columns]);
    // Each column scaled to unit norm, so that the condition number compares shapes, not units.
    let scale: Vec<f64> = (0..columns)
        .map(|c| {
            let n = a.column(c).norm();
            if n > 0.0 { n } else { 1.0 }
        })
        .collect();
    let scaled = DMatrix::from_fn(rows.len(), columns, |r, c| a[(r, c)] / scale[c]);
    let svd = scaled.svd(true, true);
    let (max, min) = svd
        .singular_values
        .iter()
        .fold((0.0f64, f64::INFINITY), |(hi, lo), &s| {
            (hi.max(s), lo.min(s))
        });
    let condition = if min > 0.0 { max / min } else { f64::INFINITY };
    if !condition.is_finite() || condition > 1e8 {
        return Err(CalibrationError::Degenerate { what, condition });
    }
    let x = svd
        .solve(&y, 1e-12)
        .map_err(|_| CalibrationError::Degenerate { what, condition })?;
    let coefficients: Vec<f64> = (0..columns).map(|c| x[c] / scale[c]).collect();
    let residual = &y - &a * DVector::from_column_slice(&coefficients);
    let rms_residual = (residual.norm_squared() / rows.len() as f64).sqrt();
    if coefficients.iter().any(|c| !c.is_finite()) {
        return Err(CalibrationError::Degenerate { what, condition });
    }
    Ok(Solution {
        coefficients,
        rms_residual,
        condition,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_through_noisy_points_is_recovered() {
        let mut rng = crate::rng::Rng::new(3);
        let rows: Vec<Vec<f64>> = (0..500)
            .map(|k| {
                let x = f64::from(k) / 100.0;
                vec![x, 1.0, 2.5 * x - 0.7 + 0.01 * rng.normal()]
            })
            .collect();
        let s = least_squares("line", 2, &rows).expect("fit");
        assert!((s.coefficients[0] - 2.5).abs() < 2e-3, "{s:?}");
        assert!((s.coefficients[1] + 0.7).abs() < 5e-3, "{s:?}");
        assert!((s.rms_residual - 0.01).abs() < 2e-3, "{s:?}");
    }

    #[test]
    fn collinear_bases_and_too_few_rows_are_refused_by_name() {
        let rows: Vec<Vec<f64>> = (0..50)
            .map(|k| {
                let x = f64::from(k);
                vec![x, 2.0 * x, x]
            })
            .collect();
        assert!(matches!(
            least_squares("twins", 2, &rows),
            Err(CalibrationError::Degenerate { what: "twins", .. })
        ));
        assert!(matches!(
            least_squares("short", 2, &rows[..4]),
            Err(CalibrationError::TooFewSamples { what: "short", .. })
        ));
    }
}
