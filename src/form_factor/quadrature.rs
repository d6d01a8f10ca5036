//! Polygon to polygon by quadrature: the exact inner kernel (Lambert's contour
//! integral, [`super::analytic`]) at Gauss–Legendre points on the source of the
//! energy, F_{i→j} = (1/A_i) ∫_{A_i} F(dA → A_j) dA (Cohen & Wallace 1993, §4.6).
//!
//! The inner kernel is exact, so only the outer area integral is approximated.
//! For separated polygons the integrand is analytic and the error falls
//! exponentially with the order (unit squares 1 apart: 4e-11 at order 8; 0.1
//! apart: 4e-6 at order 8, 1e-10 at 24). Where the source touches the
//! receiver's plane (polygons sharing an edge or a vertex, a wall standing on a
//! floor) F(x → A) is not smooth at the touching corners. Gauss points never
//! reach them, so the inner kernel stays finite, and from order 10 on
//! ([`GRADED_FROM_ORDER`]) the points are graded towards them, so that the
//! error falls about as order⁻¹⁰: for Howell's perpendicular rectangles sharing
//! an edge (worst case), 2e-3 at order 4, 5e-4 at 8 (plain), 3e-5 at 10,
//! 1.3e-7 at 16, 9e-11 at 32 (`tests/form_factor.rs`): 1e-6 needs order 16,
//! 1e-9 order 32.
//! A receiver touching the source's interior along a line (a block standing on
//! a floor, seen from the floor) converges only algebraically: subdivide.
//!
//! [`adaptive`] chooses the order itself: it doubles it until two estimates
//! agree to a tolerance (default [`DEFAULT_TOLERANCE`]), and subdivides the
//! source where that does not happen by [`ADAPTIVE_MAX_ORDER`]. Polygons that
//! share an edge at any angle then meet 1e-6 (`tests/form_factor.rs`, against
//! `experiments/data/view_factors_numerical.json`).

use super::analytic;
use crate::geometry::Polygon;
use crate::math::{PI, Real};
use std::borrow::Cow;
use std::sync::OnceLock;

/// A Gauss–Legendre rule on [0, 1]: `nodes[i]` with `weights[i]` (the weights sum to 1).
#[derive(Clone, Debug, PartialEq)]
pub struct GaussLegendre {
    /// The nodes in (0, 1), increasing.
    pub nodes: Vec<Real>,
    /// The weights, positive, summing to 1.
    pub weights: Vec<Real>,
}

impl GaussLegendre {
    /// The `order`-point rule (order 0 is taken as 1), computed by Newton's
    /// iteration on the Legendre recurrence; exact for polynomials of degree
    /// 2·order − 1.
    pub fn new(order: usize) -> GaussLegendre {
        let n = order.max(1);
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        for i in 0..n.div_ceil(2) {
            // Start from Tricomi's estimate of the i-th root, largest first.
            let mut x = (PI * (i as Real + 0.75) / (n as Real + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre(n, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() <= 1e-16 {
                    break;
                }
            }
            let (_, d) = legendre(n, x);
            dp = if d.is_finite() { d } else { dp };
            // Map [-1, 1] to [0, 1]: nodes (1 ± x)/2, weights halved.
            let w = 1.0 / ((1.0 - x * x) * dp * dp);
            nodes[i] = 0.5 * (1.0 - x);
            nodes[n - 1 - i] = 0.5 * (1.0 + x);
            weights[i] = w;
            weights[n - 1 - i] = w;
        }
        if n % 2 == 1 {
            nodes[n / 2] = 0.5;
        }
        GaussLegendre { nodes, weights }
    }

    /// The number of points.
    pub fn order(&self) -> usize {
        self.nodes.len()
    }
}

/// P_n(x) and P_n'(x) by the three-term recurrence.
fn legendre(n: usize, x: Real) -> (Real, Real) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let k = k as Real;
        let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    let d = n as Real * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

/// Orders up to this are computed once and kept for the life of the program.
const CACHED_ORDERS: usize = 256;

/// The Gauss–Legendre rule of `order` on [0, 1] (order 0 is taken as 1):
/// borrowed from a process-wide cache for orders up to 256, computed afresh above.
pub fn rule(order: usize) -> Cow<'static, GaussLegendre> {
    static CACHE: [OnceLock<GaussLegendre>; CACHED_ORDERS + 1] =
        [const { OnceLock::new() }; CACHED_ORDERS + 1];
    let order = order.max(1);
    match CACHE.get(order) {
        Some(cell) => Cow::Borrowed(cell.get_or_init(|| GaussLegendre::new(order))),
        None => Cow::Owned(GaussLegendre::new(order)),
    }
}

/// F_{from→to} = (1/A_from) ∫_from F(dA → A_to) dA, unoccluded: the exact
/// point-to-polygon kernel at order × order Gauss–Legendre points of
/// `from`'s (u, v) map ([`Polygon::point_at`], weighted by
/// [`Polygon::jacobian_at`]).
///
/// Cost: order² point-to-polygon evaluations (`Kernel::cost`). Neutral value: 0
/// when `from` has zero area or `to` is behind, edge-on or coplanar.
pub fn polygon_to_polygon(from: &Polygon, to: &Polygon, order: usize) -> Real {
    polygon_to_polygon_with(from, to, &rule(order))
}

/// [`polygon_to_polygon`] with a rule the caller already holds.
pub fn polygon_to_polygon_with(from: &Polygon, to: &Polygon, rule: &GaussLegendre) -> Real {
    let area = from.area();
    if area <= 0.0 || !area.is_finite() {
        return 0.0;
    }
    let n = from.normal();
    let (grade_u, grade_v) = if rule.order() >= GRADED_FROM_ORDER {
        grading(from, to)
    } else {
        (Grade::None, Grade::None)
    };
    let mut sum = 0.0;
    for (&tv, &wv) in rule.nodes.iter().zip(&rule.weights) {
        let (v, wv) = grade_v.map(tv, wv);
        let mut inner = 0.0;
        for (&tu, &wu) in rule.nodes.iter().zip(&rule.weights) {
            let (u, wu) = grade_u.map(tu, wu);
            let x = from.point_at(u, v);
            let j = from.jacobian_at(u, v);
            inner += wu * j * analytic::point_to_polygon(x, n, to);
        }
        sum += wv * inner;
    }
    (sum / area).max(0.0)
}

/// The adaptive rule's default tolerance: it stops when two successive
/// estimates of F agree to 1e-9 (absolute; F ≤ 1).
pub const DEFAULT_TOLERANCE: Real = 1e-9;

/// The highest order the adaptive rule doubles to before it subdivides (256:
/// the largest cached rule; 65 536 kernel evaluations).
pub const ADAPTIVE_MAX_ORDER: usize = 256;

/// How many times the adaptive rule may split the source in four (3: pieces
/// of 1/64 of its area), where doubling the order alone does not converge.
pub const ADAPTIVE_MAX_DEPTH: u32 = 3;

/// An adaptive estimate of F and what it took.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adaptive {
    /// F_{from→to}.
    pub value: Real,
    /// Point-to-polygon kernel evaluations.
    pub evals: u64,
    /// Whether every piece met the tolerance (false: the last estimates,
    /// at [`ADAPTIVE_MAX_ORDER`] and [`ADAPTIVE_MAX_DEPTH`], still differed).
    pub converged: bool,
}

/// F_{from→to}, unoccluded, to within `tolerance` with no order chosen by
/// hand: the order doubles from 2 ([`polygon_to_polygon`], graded from
/// [`GRADED_FROM_ORDER`]) until two successive estimates agree to
/// `tolerance`, and the finer one is kept. Where they still differ at
/// [`ADAPTIVE_MAX_ORDER`], `from` is split in four ([`Polygon::split4`]) and F
/// is the area-weighted mean of its pieces', each to the same tolerance (so
/// the mean's error stays within it), down to [`ADAPTIVE_MAX_DEPTH`] splits.
pub fn adaptive(from: &Polygon, to: &Polygon, tolerance: Real) -> Adaptive {
    adaptive_at(from, to, tolerance, 0)
}

fn adaptive_at(from: &Polygon, to: &Polygon, tolerance: Real, depth: u32) -> Adaptive {
    let mut order = 2;
    let mut evals = (order * order) as u64;
    let mut coarse = polygon_to_polygon(from, to, order);
    while order < ADAPTIVE_MAX_ORDER {
        order *= 2;
        evals += (order * order) as u64;
        let fine = polygon_to_polygon(from, to, order);
        if (fine - coarse).abs() <= tolerance {
            return Adaptive {
                value: fine,
                evals,
                converged: true,
            };
        }
        coarse = fine;
    }
    if depth >= ADAPTIVE_MAX_DEPTH || from.area() <= 0.0 {
        return Adaptive {
            value: coarse,
            evals,
            converged: false,
        };
    }
    let area = from.area();
    let mut out = Adaptive {
        value: 0.0,
        evals,
        converged: true,
    };
    for piece in from.split4() {
        let a = adaptive_at(&piece, to, tolerance, depth + 1);
        out.value += a.value * piece.area() / area;
        out.evals += a.evals;
        out.converged &= a.converged;
    }
    out
}

/// Orders from which the points are graded towards touching corners. Below it,
/// too few points are left away from the corners and plain Gauss–Legendre does
/// better (order 2 on perpendicular unit squares: 2e-3 plain, 4e-2 graded;
/// from order 10 on, grading wins on every catalog case but the symmetric one).
pub const GRADED_FROM_ORDER: usize = 10;

/// How the Gauss points of one parameter direction are graded. Where the source
/// touches the receiver's plane (polygons sharing an edge or a vertex, a wall
/// standing on a floor), F(x → A) is not smooth at the touching corners: it
/// tends to a limit that depends on the direction of approach. Gauss points
/// never reach the corner, so the kernel stays finite, but plain Gauss–Legendre
/// then converges only algebraically and slowly. Clustering the points towards
/// such ends (s = t³ at one end, the quintic smoothstep at both) restores fast
/// convergence (see the module's figures).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Grade {
    /// The integrand is smooth up to both ends.
    None,
    /// Cluster towards parameter 0: s = t³, ds = 3t² dt.
    AtZero,
    /// Cluster towards parameter 1: s = 1 − (1 − t)³.
    AtOne,
    /// Cluster towards both ends: s = t³(10 − 15t + 6t²), ds = 30t²(1 − t)² dt.
    Both,
}

impl Grade {
    /// The graded node and weight for the rule's node `t` with weight `w`.
    #[inline]
    fn map(self, t: Real, w: Real) -> (Real, Real) {
        match self {
            Grade::None => (t, w),
            Grade::AtZero => (t * t * t, 3.0 * t * t * w),
            Grade::AtOne => {
                let s = 1.0 - t;
                (1.0 - s * s * s, 3.0 * s * s * w)
            }
            Grade::Both => {
                let st = t * (1.0 - t);
                (
                    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t),
                    30.0 * st * st * w,
                )
            }
        }
    }

    fn towards(at_zero: bool, at_one: bool) -> Grade {
        match (at_zero, at_one) {
            (false, false) => Grade::None,
            (true, false) => Grade::AtZero,
            (false, true) => Grade::AtOne,
            (true, true) => Grade::Both,
        }
    }
}

/// The grading of each parameter direction (u, v) of `from`: towards each end
/// of that direction with a corner of `from`'s (u, v) square lying in `to`'s
/// plane (within 1e-9 of the pair's size).
fn grading(from: &Polygon, to: &Polygon) -> (Grade, Grade) {
    let nt = to.normal();
    let origin = to.vertices()[0];
    let tol = 1e-9 * from.max_edge_length().max(to.max_edge_length());
    let on_plane = |u: Real, v: Real| (from.point_at(u, v) - origin).dot(nt).abs() <= tol;
    let (c00, c10, c11, c01) = (
        on_plane(0.0, 0.0),
        on_plane(1.0, 0.0),
        on_plane(1.0, 1.0),
        on_plane(0.0, 1.0),
    );
    (
        Grade::towards(c00 || c01, c10 || c11),
        Grade::towards(c00 || c10, c01 || c11),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_integrate_polynomials_exactly() {
        for order in [1, 2, 3, 4, 7, 16, 40, 101] {
            let r = GaussLegendre::new(order);
            let total: Real = r.weights.iter().sum();
            assert!((total - 1.0).abs() < 1e-13, "order {order}: Σw = {total}");
            // ∫₀¹ x^d dx = 1/(d+1) for d ≤ 2·order − 1.
            let d = (2 * order - 1) as i32;
            let q: Real = r
                .nodes
                .iter()
                .zip(&r.weights)
                .map(|(x, w)| w * x.powi(d))
                .sum();
            let exact = 1.0 / (d as Real + 1.0);
            assert!((q - exact).abs() < 1e-13, "order {order}: {q} vs {exact}");
            assert!(r.nodes.windows(2).all(|w| w[0] < w[1]));
            assert!(r.nodes.iter().all(|&x| x > 0.0 && x < 1.0));
        }
    }

    #[test]
    fn cached_rule_matches_fresh() {
        assert_eq!(*rule(5), GaussLegendre::new(5));
        assert_eq!(rule(0).order(), 1);
        assert_eq!(rule(300).order(), 300);
    }
}
