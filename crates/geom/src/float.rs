//! Floating-point error bounds used by the robust kernels.

/// Half an ulp of 1.0 in f32: the unit roundoff of one correctly rounded operation.
pub const MACHINE_EPSILON: f32 = f32::EPSILON * 0.5;

/// The bound γ(n) = nε / (1 − nε) on the relative error of n chained roundings
/// (Higham 2002; pbrt-v4 `gamma`).
#[inline]
pub const fn gamma(n: i32) -> f32 {
    let ne = n as f32 * MACHINE_EPSILON;
    ne / (1.0 - ne)
}

/// `x` rounded to an `f32` no larger than it (bounds rounded outwards).
#[inline]
pub fn round_down(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x { f.next_down() } else { f }
}

/// `x` rounded to an `f32` no smaller than it.
#[inline]
pub fn round_up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x { f.next_up() } else { f }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_grows_with_n_and_is_tiny() {
        assert!(gamma(1) > 0.0);
        assert!(gamma(3) > gamma(1));
        assert!(gamma(3) < 1e-6);
        assert_eq!(gamma(0), 0.0);
    }

    #[test]
    fn outward_rounding_brackets_the_value() {
        let x = 0.1f64;
        assert!((round_down(x) as f64) <= x && (round_up(x) as f64) >= x);
        assert_eq!(round_up(x).next_down(), round_down(x));
        assert_eq!((round_down(0.5), round_up(0.5)), (0.5, 0.5));
    }
}
