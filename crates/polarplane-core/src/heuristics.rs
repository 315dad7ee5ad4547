//! The paper's heuristic visibility methods, Visibility_1, _2 and _3 (§3.1).
//!
//! The paper names the inputs of each heuristic but not its formula. The
//! formulas here use exactly those inputs; their reasoning, and the fit of
//! their free parameters against the exact polar-plane method, are in
//! docs/visibility.md (the fitted values are `HEURISTIC_DEFAULTS` in
//! python/polarplane/illuminate.py; the `Default`s here are round guesses
//! for tests). Each returns, per leaf, a visibility factor `V` in
//! [0, 1]: the leaf's occluded sky illuminance is estimated as `V` times its
//! unoccluded illuminance (from the orientation table).
//!
//! All three are far cheaper than the exact method: `v1` is O(L T) for T
//! trees, `v2` and `v3` visit every ordered pair of leaves once, O(L^2) with
//! a few flops each.

use crate::error::{Error, Result};
use crate::geometry::DVec3;
use rayon::prelude::*;

/// Parameters of Visibility_1: `V = v0 + (1 - v0) exp(-k l / R)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V1Params {
    /// Visibility floor `v0` (sky seen through gaps even deep inside) [-].
    pub floor: f64,
    /// Extinction `k` per crown radius of path [-].
    pub extinction: f64,
}

impl Default for V1Params {
    fn default() -> Self {
        V1Params {
            floor: 0.1,
            extinction: 1.0,
        }
    }
}

/// A tree's crown as Visibility_1 sees it: a ball.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crown {
    /// Centre: the mean of the tree's leaf centres [m].
    pub center: DVec3,
    /// Radius: the largest distance of one of its leaf centres from the centre
    /// [m] >= 0 (0: a tree of one leaf, no crown to cross).
    pub radius: f64,
}

/// Visibility_1 (paper Fig. 2): from the cosine between the leaf's and the
/// sun's position vectors (seen from the tree centre) and the leaf's distance
/// to the centre.
///
/// With `cos_psi` that cosine and `r = d / R` the leaf's distance over the
/// crown radius, the path from the leaf towards the sun inside a spherical
/// crown is `l / R = -r cos_psi + sqrt(1 - r^2 (1 - cos_psi^2))` (zero for a
/// leaf on the sunward surface, two radii through the middle from the far
/// side), and the visibility decays with it like Beer's law,
/// `V = v0 + (1 - v0) exp(-k l / R)`.
///
/// Several trees (an orchard): each leaf's own crown as above, and every
/// other crown the ray from the leaf towards the sun crosses adds its chord
/// over its own radius, `l_t / R_t` (the same medium, so the same `k`).
///
/// `centers` (L) [m]; `crown_of` (L) the index of each leaf's crown in
/// `crowns`; `sun` a vector towards the sun. Returns V (L).
pub fn visibility_1(
    centers: &[DVec3],
    crown_of: &[usize],
    crowns: &[Crown],
    sun: DVec3,
    params: V1Params,
) -> Result<Vec<f64>> {
    if crown_of.len() != centers.len() {
        return Err(Error::parameter(
            "crown_of",
            format!(
                "needs one crown per leaf: {} for {} leaves",
                crown_of.len(),
                centers.len()
            ),
        ));
    }
    if let Some(&t) = crown_of.iter().find(|&&t| t >= crowns.len()) {
        return Err(Error::parameter(
            "crown_of",
            format!("names crown {t}, but there are {} crowns", crowns.len()),
        ));
    }
    for (t, c) in crowns.iter().enumerate() {
        if !(c.radius >= 0.0 && c.radius.is_finite() && c.center.is_finite()) {
            return Err(Error::parameter(
                "crowns",
                format!(
                    "crown {t}: needs a finite centre and a radius >= 0 [m], got {:?} and {}",
                    c.center, c.radius
                ),
            ));
        }
    }
    if !(0.0..=1.0).contains(&params.floor) {
        return Err(Error::parameter(
            "floor",
            format!("must lie in [0, 1] (a visibility), got {}", params.floor),
        ));
    }
    if !(params.extinction >= 0.0 && params.extinction.is_finite()) {
        return Err(Error::parameter(
            "extinction",
            format!("must be finite and >= 0, got {}", params.extinction),
        ));
    }
    let sun = sun.normalize();
    if !sun.is_finite() {
        return Err(Error::parameter(
            "sun",
            format!("must be a nonzero finite direction, got {sun:?}"),
        ));
    }
    Ok(centers
        .par_iter()
        .zip(crown_of.par_iter())
        .map(|(&c, &own)| {
            let mut path = own_path(c, crowns[own], sun);
            if crowns.len() > 1 {
                for (t, crown) in crowns.iter().enumerate() {
                    if t != own && crown.radius > 0.0 {
                        path += forward_chord(c, *crown, sun) / crown.radius;
                    }
                }
            }
            // At most 1, as a visibility: `floor + (1 - floor)` can round
            // above it.
            (params.floor + (1.0 - params.floor) * (-params.extinction * path).exp()).min(1.0)
        })
        .collect())
}

/// The path from a leaf at `c` towards `sun` (unit) inside its own crown,
/// over the crown's radius [-]; the leaf's distance is clamped to the
/// radius, so a leaf on (or past) the surface facing the sun has none.
fn own_path(c: DVec3, crown: Crown, sun: DVec3) -> f64 {
    if crown.radius == 0.0 {
        return 0.0;
    }
    let d = c - crown.center;
    let r = (d.length() / crown.radius).min(1.0);
    let cos_psi = if d.length() > 0.0 {
        d.normalize().dot(sun)
    } else {
        0.0
    };
    // Never below 0: at r = 1 facing the sun the two terms cancel, and
    // rounded to -1e-14 they made V1 = 1 + 2.5e-12 (7 % of the leaves outside
    // a crown on its sunward side).
    (-r * cos_psi + (1.0 - r * r * (1.0 - cos_psi * cos_psi)).max(0.0).sqrt()).max(0.0)
}

/// The length of the ray from `c` along `sun` (unit) inside the ball `crown`
/// [m]: 0 when it misses the ball or the ball lies behind.
fn forward_chord(c: DVec3, crown: Crown, sun: DVec3) -> f64 {
    let q = c - crown.center;
    let b = q.dot(sun);
    let disc = b * b - (q.length_squared() - crown.radius * crown.radius);
    if disc <= 0.0 {
        return 0.0;
    }
    let s = disc.sqrt();
    ((-b + s).max(0.0) - (-b - s).max(0.0)).max(0.0)
}

/// Parameters of Visibility_2: per occluding pair
/// `o_ij = A_j (a + b |N_i . N_j|) / (π d_ij^2)`, `V = (1 + Σ_j o_ij / k)^(-k)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V2Params {
    /// `a`: occlusion of a leaf seen edge-on relative to its area [-].
    pub edge_on: f64,
    /// `b`: the extra occlusion of a leaf parallel to the receiver [-].
    pub parallel: f64,
    /// `k` > 0: dispersion of the occluded sky, the negative-binomial clumping
    /// parameter (small: occluders bunched in few parts of the sky, so they
    /// overlap and hide less; infinite: randomly dispersed, `V = exp(-Σ o)`) [-].
    pub dispersion: f64,
}

impl Default for V2Params {
    fn default() -> Self {
        V2Params {
            edge_on: 0.3,
            parallel: 0.7,
            dispersion: 1.0,
        }
    }
}

/// Visibility_2 (paper Figs. 3, 4): from the leaves outside leaf i (those in
/// front of its tangent plane), for each such pair the distance between the
/// two leaves and the cosine of the angle between their normals, and the
/// dispersion of the occluded sky.
///
/// Leaf j hides about its apparent area over the hemisphere seen from i,
/// `A_j |cos| / (π d^2)` (`d^2` floored at the mean leaf area, so that two
/// leaves at one place do not hide a whole sky); with only the normals' angle
/// known, the apparent area is `a + b |N_i . N_j|` times `A_j` (`b > 0`:
/// largest for parallel leaves, Fig. 4(b); `b < 0`: for perpendicular ones,
/// Fig. 4(c); the fit decides). Occluders overlap, so the sky left visible is the gap fraction
/// of the negative binomial model of foliage, `V = (1 + Σ o_ij / k)^(-k)`:
/// the dispersion `k` says how bunched the occluded patches are (`k -> ∞`:
/// randomly dispersed, Poisson, `exp(-Σ o)`; small `k`: clumped, more sky
/// left for the same total). `a >= 0` and `a + b >= 0` keep every `o_ij >= 0`.
///
/// `centers`, `normals` (unit) and `areas` [m^2] per leaf. Returns V (L).
pub fn visibility_2(
    centers: &[DVec3],
    normals: &[DVec3],
    areas: &[f64],
    params: V2Params,
) -> Result<Vec<f64>> {
    check_leaves(centers, normals, areas)?;
    check_pair_law(params.edge_on, params.parallel, params.dispersion)?;
    let min_d2 = min_distance2(areas);
    Ok((0..centers.len())
        .into_par_iter()
        .with_min_len(16)
        .map(|i| {
            let (pi, ni) = (centers[i], normals[i]);
            let mut sum = 0.0;
            for j in 0..centers.len() {
                let d = centers[j] - pi;
                let along = d.dot(ni);
                if j == i || along <= 0.0 {
                    continue; // not outside leaf i
                }
                let d2 = d.length_squared().max(min_d2);
                let cos_n = normals_cosine(ni, normals[j]);
                sum += areas[j] * (params.edge_on + params.parallel * cos_n)
                    / (std::f64::consts::PI * d2);
            }
            gap_fraction(sum, params.dispersion)
        })
        .collect())
}

/// `|N_i . N_j|` of two leaves' normals, at most 1: normals are taken within
/// 1e-6 of unit length, and past 1 a law with `a + b = 0` would hide a
/// negative area (V above 1).
fn normals_cosine(ni: DVec3, nj: DVec3) -> f64 {
    ni.dot(nj).abs().min(1.0)
}

/// Refuses an apparent-area law `a + b |cos|` that goes negative on [0, 1],
/// and a dispersion that is not positive (infinity is allowed: Poisson).
fn check_pair_law(edge_on: f64, parallel: f64, dispersion: f64) -> Result<()> {
    if !(edge_on >= 0.0 && edge_on + parallel >= 0.0 && parallel.is_finite() && edge_on.is_finite())
    {
        return Err(Error::parameter(
            "edge_on",
            format!(
                "edge_on and edge_on + parallel must be finite and >= 0, got {edge_on} and {}",
                edge_on + parallel
            ),
        ));
    }
    if dispersion.is_nan() || dispersion <= 0.0 {
        return Err(Error::parameter(
            "dispersion",
            format!("must be > 0 (inf for randomly dispersed occluders), got {dispersion}"),
        ));
    }
    Ok(())
}

/// The negative binomial gap fraction `(1 + s / k)^(-k)` [-] of an expected
/// occluded amount `s >= 0` with dispersion `k > 0`; `exp(-s)` as `k -> ∞`.
fn gap_fraction(s: f64, k: f64) -> f64 {
    if k.is_infinite() {
        (-s).exp()
    } else {
        (-k * (s / k).ln_1p()).exp()
    }
}

/// Parameters of Visibility_3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V3Params {
    /// `a`: apparent area of an edge-on occluder relative to its area [-].
    pub edge_on: f64,
    /// `b`: extra apparent area of an occluder parallel to the receiver [-].
    pub parallel: f64,
    /// `k` > 0: dispersion of the occluded sectors (as in [`V2Params`]) [-].
    pub dispersion: f64,
    /// `β`: how much brighter the visible sectors are for a leaf facing the sun [-].
    pub sun_boost: f64,
}

impl Default for V3Params {
    fn default() -> Self {
        V3Params {
            edge_on: 0.3,
            parallel: 0.7,
            dispersion: 1.0,
            sun_boost: 0.2,
        }
    }
}

/// Visibility_3 (paper Fig. 5): estimates the number of occluded polar-plane
/// sectors, per occluder from the distance `d_ij`, the angle between the two
/// normals, and the angle `θ_ij` between `N_i` and leaf j's position vector
/// relative to leaf i; and raises the visible sectors' luminance for leaves
/// facing the sun.
///
/// Leaf j covers about `F_ij = A_j cos θ_ij (a + b |N_i . N_j|) / (π d^2)`
/// of i's polar plane (a point-to-patch form factor: cosine at the receiver
/// from `θ_ij`, `cos θ_ij = (c_j - c_i) . N_i / d_ij`, apparent area from the
/// normals; `d^2` floored at the mean leaf area, as in [`visibility_2`]), so
/// about `n m F_ij` sectors.
/// Overlapping covers leave `n m (1 + Σ F_ij / k)^(-k)` sectors visible (the
/// negative binomial gap fraction of [`visibility_2`]). The
/// visible fraction is raised by `1 + β max(0, N_i . s)` for each hour's sun
/// direction `s`, since for a leaf facing the sun the sectors left open are
/// more often the bright circumsolar ones, and capped at 1.
///
/// `suns` (H) unit vectors (zero vector for a sun below the horizon).
/// Returns V as (L, H), leaf-major.
pub fn visibility_3(
    centers: &[DVec3],
    normals: &[DVec3],
    areas: &[f64],
    suns: &[DVec3],
    params: V3Params,
) -> Result<Vec<f64>> {
    check_leaves(centers, normals, areas)?;
    check_pair_law(params.edge_on, params.parallel, params.dispersion)?;
    if !(params.sun_boost >= 0.0 && params.sun_boost.is_finite()) {
        return Err(Error::parameter(
            "sun_boost",
            format!("must be finite and >= 0, got {}", params.sun_boost),
        ));
    }
    // A NaN sun compared as "below the horizon" and a long one boosted by
    // its length: only unit vectors and the zero vector are suns.
    if let Some((i, s)) = suns
        .iter()
        .enumerate()
        .find(|(_, s)| !(**s == DVec3::ZERO || (s.length() - 1.0).abs() <= 1e-6))
    {
        return Err(Error::parameter(
            "suns",
            format!(
                "entry {i} must be a unit vector, or zero for a sun below the horizon, got {s}"
            ),
        ));
    }
    let min_d2 = min_distance2(areas);
    let h = suns.len();
    let mut out = vec![0.0; centers.len() * h];
    out.par_chunks_mut(h.max(1))
        .enumerate()
        .with_min_len(16)
        .for_each(|(i, row)| {
            let (pi, ni) = (centers[i], normals[i]);
            let mut sum = 0.0;
            for j in 0..centers.len() {
                let d = centers[j] - pi;
                let along = d.dot(ni);
                if j == i || along <= 0.0 {
                    continue;
                }
                // The true angle's cosine; only the distance of the form
                // factor's 1 / d^2 is floored.
                let cos_theta = along / d.length();
                let d2 = d.length_squared().max(min_d2);
                let cos_n = normals_cosine(ni, normals[j]);
                sum += areas[j] * cos_theta * (params.edge_on + params.parallel * cos_n)
                    / (std::f64::consts::PI * d2);
            }
            let visible = gap_fraction(sum, params.dispersion);
            for (v, s) in row.iter_mut().zip(suns) {
                let facing = ni.dot(*s).max(0.0);
                *v = (visible * (1.0 + params.sun_boost * facing)).min(1.0);
            }
        });
    Ok(out)
}

/// Refuses leaf arrays of unequal length, non-unit normals or bad areas.
fn check_leaves(centers: &[DVec3], normals: &[DVec3], areas: &[f64]) -> Result<()> {
    if centers.len() != normals.len() || centers.len() != areas.len() {
        return Err(Error::parameter(
            "normals",
            format!(
                "needs one normal and one area per leaf: {} centres, {} normals, {} areas",
                centers.len(),
                normals.len(),
                areas.len()
            ),
        ));
    }
    for i in 0..centers.len() {
        if !centers[i].is_finite() {
            return Err(Error::geometry("leaf", i, "has a non-finite centre"));
        }
        if !normals[i].is_finite() || (normals[i].length() - 1.0).abs() > 1e-6 {
            return Err(Error::geometry("leaf", i, "normal is not a unit vector"));
        }
        if !(areas[i] > 0.0 && areas[i].is_finite()) {
            return Err(Error::geometry("leaf", i, "area must be positive [m^2]"));
        }
    }
    Ok(())
}

/// A floor for squared distances [m^2]: about a leaf's own area, so that two
/// leaves at one place do not hide each other's whole sky.
fn min_distance2(areas: &[f64]) -> f64 {
    let mean = areas.iter().sum::<f64>() / areas.len().max(1) as f64;
    mean.max(1e-12)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn v1_is_one_on_the_sunward_surface_and_falls_inward() {
        let p = V1Params {
            floor: 0.0,
            extinction: 1.0,
        };
        let sun = DVec3::Z;
        let c = DVec3::ZERO;
        let crown = [Crown {
            center: c,
            radius: 2.0,
        }];
        let v = visibility_1(
            &[DVec3::new(0.0, 0.0, 2.0), c, DVec3::new(0.0, 0.0, -2.0)],
            &[0, 0, 0],
            &crown,
            sun,
            p,
        )
        .unwrap();
        assert!((v[0] - 1.0).abs() < 1e-12); // no crown between it and the sun
        assert!((v[1] - (-1.0f64).exp()).abs() < 1e-12); // one radius of path
        assert!((v[2] - (-2.0f64).exp()).abs() < 1e-12); // the whole diameter

        // A tree of one leaf has no crown to cross.
        let lone = [Crown {
            center: c,
            radius: 0.0,
        }];
        assert_eq!(visibility_1(&[c], &[0], &lone, sun, p).unwrap(), vec![1.0]);
    }

    #[test]
    fn v1_counts_the_chords_of_the_other_crowns_on_the_sun_path() {
        let p = V1Params {
            floor: 0.0,
            extinction: 1.0,
        };
        // Two crowns of radius 1 and 2, 10 m apart along x; a leaf at the first
        // one's centre. A sun along +x crosses the second's diameter (4 m, 2
        // radii of its own); a sun 0.1 m off its centre at its distance a chord
        // 2 sqrt(R^2 - b^2) with b its impact parameter; a sun along -x none.
        let crowns = [
            Crown {
                center: DVec3::ZERO,
                radius: 1.0,
            },
            Crown {
                center: DVec3::new(10.0, 0.0, 0.0),
                radius: 2.0,
            },
        ];
        let leaf = [DVec3::ZERO];
        let v = |sun: DVec3| visibility_1(&leaf, &[0], &crowns, sun, p).unwrap()[0];
        assert!((v(DVec3::X) - (-1.0f64 - 2.0).exp()).abs() < 1e-12);
        assert!((v(-DVec3::X) - (-1.0f64).exp()).abs() < 1e-12);
        let sun = DVec3::new(10.0, 1.5, 0.0).normalize();
        let b = 10.0 * (1.5f64).atan2(10.0).sin(); // distance of the far centre from the ray
        let chord = 2.0 * (4.0 - b * b).sqrt();
        assert!((v(sun) - (-1.0 - chord / 2.0f64).exp()).abs() < 1e-12);
        // A leaf of the first crown inside the second's ball (crowns
        // overlapping) counts only the 3 m in front of it; past its own
        // crown's sunward surface it has no own path.
        let inside = [DVec3::new(9.0, 0.0, 0.0)];
        let w = visibility_1(&inside, &[0], &crowns, DVec3::X, p).unwrap()[0];
        assert!((w - (-3.0f64 / 2.0).exp()).abs() < 1e-12);
        for (crown_of, ok) in [(vec![0usize], true), (vec![2], false), (vec![], false)] {
            assert_eq!(
                visibility_1(&leaf, &crown_of, &crowns, DVec3::X, p).is_ok(),
                ok
            );
        }
        let bad = [Crown {
            center: DVec3::ZERO,
            radius: -1.0,
        }];
        assert!(visibility_1(&leaf, &[0], &bad, DVec3::X, p).is_err());
        assert!(visibility_1(&leaf, &[0], &crowns, DVec3::ZERO, p).is_err());
    }

    #[test]
    fn out_of_range_v1_and_v3_parameters_are_refused() {
        let c = DVec3::ZERO;
        for (floor, extinction) in [
            (-0.1, 1.0),
            (1.5, 1.0),
            (f64::NAN, 1.0),
            (0.5, -1.0),
            (0.5, f64::INFINITY),
        ] {
            let p = V1Params { floor, extinction };
            let crown = [Crown {
                center: c,
                radius: 1.0,
            }];
            let e = visibility_1(&[c], &[0], &crown, DVec3::Z, p);
            assert!(matches!(e, Err(Error::Parameter { .. })), "{p:?}");
        }
        for sun_boost in [-0.5, f64::NAN, f64::INFINITY] {
            let p = V3Params {
                sun_boost,
                ..V3Params::default()
            };
            let e = visibility_3(&[c], &[DVec3::Z], &[1.0], &[DVec3::Z], p);
            assert!(matches!(e, Err(Error::Parameter { .. })), "{sun_boost}");
        }
        // Suns are unit vectors, or zero below the horizon; a NaN sun was
        // taken for one below the horizon, a long one boosted by its length.
        let p = V3Params::default();
        for bad in [
            DVec3::new(f64::NAN, 0.0, 1.0),
            DVec3::Z * 5.0,
            DVec3::X * 1e-3,
        ] {
            let e = visibility_3(&[c], &[DVec3::Z], &[1.0], &[DVec3::Z, bad], p).unwrap_err();
            assert!(
                e.to_string().starts_with("suns: entry 1 must be a unit"),
                "{e}"
            );
        }
        assert!(visibility_3(&[c], &[DVec3::Z], &[1.0], &[DVec3::ZERO, -DVec3::Z], p).is_ok());
    }

    #[test]
    fn v2_single_occluder_matches_its_form_factor_estimate() {
        // A small leaf of area A straight above, parallel, at distance d:
        // o = A (a + b) / (π d^2); V = exp(-o) (k = ∞).
        let a = 0.01;
        let d = 1.0;
        let p = V2Params {
            edge_on: 0.0,
            parallel: 1.0,
            dispersion: f64::INFINITY,
        };
        let v = visibility_2(
            &[DVec3::ZERO, DVec3::new(0.0, 0.0, d)],
            &[DVec3::Z, DVec3::Z],
            &[a, a],
            p,
        )
        .unwrap();
        let want = (-a / (std::f64::consts::PI * d * d)).exp();
        assert!((v[0] - want).abs() < 1e-12);
        assert_eq!(v[1], 1.0); // leaf 0 is behind leaf 1's tangent plane
    }

    #[test]
    fn v3_counts_the_receiver_cosine_and_boosts_towards_the_sun() {
        let a = 0.01;
        let p = V3Params {
            edge_on: 1.0,
            parallel: 0.0,
            dispersion: f64::INFINITY,
            sun_boost: 0.5,
        };
        // Occluder at 60 deg from the normal: cos θ = 0.5.
        let j = DVec3::new(3f64.sqrt() / 2.0, 0.0, 0.5);
        let v = visibility_3(
            &[DVec3::ZERO, j],
            &[DVec3::Z, DVec3::Z],
            &[a, a],
            &[DVec3::ZERO, DVec3::Z],
            p,
        )
        .unwrap();
        let visible = (-a * 0.5 / std::f64::consts::PI).exp();
        assert!((v[0] - visible).abs() < 1e-12); // night: no boost
        assert!((v[1] - (visible * 1.5).min(1.0)).abs() < 1e-12);

        // Nearer than the distance floor sqrt(A) = 0.1 m: the floor replaces
        // d^2 only, cos θ stays the angle's (0.5).
        let near = visibility_3(
            &[DVec3::ZERO, j * 0.05],
            &[DVec3::Z, DVec3::Z],
            &[a, a],
            &[DVec3::ZERO],
            p,
        )
        .unwrap();
        let floored = (-a * 0.5 / (std::f64::consts::PI * a)).exp();
        assert!((near[0] - floored).abs() < 1e-12);
    }

    #[test]
    fn normals_a_hair_over_unit_length_hide_no_negative_area() {
        // a + b = 0 (legal: a parallel occluder hides nothing) with normals
        // 5e-7 longer than 1 (within the 1e-6 taken): |N_i . N_j| > 1 gave a
        // negative apparent area and V above 1.
        let long = DVec3::Z * (1.0 + 5e-7);
        let (centers, normals) = ([DVec3::ZERO, DVec3::Z * 0.5], [long, long]);
        let v2 = visibility_2(
            &centers,
            &normals,
            &[0.01, 0.01],
            V2Params {
                edge_on: 0.5,
                parallel: -0.5,
                dispersion: 1.0,
            },
        )
        .unwrap();
        let v3 = visibility_3(
            &centers,
            &normals,
            &[0.01, 0.01],
            &[DVec3::ZERO],
            V3Params {
                edge_on: 0.5,
                parallel: -0.5,
                dispersion: 1.0,
                sun_boost: 0.0,
            },
        )
        .unwrap();
        assert_eq!(v2[0], 1.0);
        assert_eq!(v3[0], 1.0);
    }

    #[test]
    fn dispersion_is_the_negative_binomial_gap_fraction() {
        // One parallel occluder straight above: s = A / (π d^2).
        let a = 0.5;
        let s = a / std::f64::consts::PI;
        let v = |k: f64| {
            let p = V2Params {
                edge_on: 0.0,
                parallel: 1.0,
                dispersion: k,
            };
            visibility_2(&[DVec3::ZERO, DVec3::Z], &[DVec3::Z, DVec3::Z], &[a, a], p).unwrap()[0]
        };
        assert!((v(1.0) - 1.0 / (1.0 + s)).abs() < 1e-12); // k = 1: 1 / (1 + s)
        assert!((v(2.0) - 1.0 / (1.0 + s / 2.0).powi(2)).abs() < 1e-12);
        assert!((v(1e9) - (-s).exp()).abs() < 1e-8); // k -> ∞: Poisson
        assert!(v(0.5) > v(1.0) && v(1.0) > v(f64::INFINITY)); // clumped hides less
        for bad in [
            (-0.1, 0.5, 1.0),
            (0.2, -0.3, 1.0),
            (0.5, 0.5, 0.0),
            (0.5, 0.5, f64::NAN),
        ] {
            let p = V2Params {
                edge_on: bad.0,
                parallel: bad.1,
                dispersion: bad.2,
            };
            let e = visibility_2(&[DVec3::ZERO], &[DVec3::Z], &[1.0], p);
            assert!(matches!(e, Err(Error::Parameter { .. })), "{bad:?}");
        }
    }

    #[test]
    fn bad_leaves_are_refused() {
        let e = visibility_2(
            &[DVec3::ZERO],
            &[DVec3::new(0.0, 0.0, 2.0)],
            &[1.0],
            V2Params::default(),
        );
        assert!(matches!(e, Err(Error::Geometry { index: 0, .. })));
        let e = visibility_2(&[DVec3::ZERO], &[DVec3::Z], &[0.0], V2Params::default());
        assert!(e.is_err());
    }
}
