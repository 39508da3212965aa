//! Contact bands and the rubbing speeds, independent of the sweep grid (docs/model.md §5.3 step 4).
//!
//! Contact comes in bands of speed: the high-speed band where the unbalance overcomes the
//! aerated film (the paper's rubbing onset), and narrow bands at the rupture fold, a few rpm
//! wide, that a coarse grid steps over. The search refines between two neighbouring grid
//! speeds wherever their states differ — the film state of a gap (full ↔ ruptured ↔ aerated),
//! the sign of the stability margin, or the contact flag — and bisects every change to
//! [`RESOLUTION_RPM`], at whole rpm. It runs in two passes, because a contact flag costs a
//! rub-impact simulation wherever neither step 1–2 nor the steady whirl settle it:
//!
//! 1. **Without simulating.** Every interval whose [`Signature`]s differ is bisected with
//!    probes that stop short of the simulation: film states, stability, and the contact flag
//!    where it is known without simulating (no contact by step 1 and stable, or the steady
//!    whirl), "needs a simulation" elsewhere.
//! 2. **Contact flags.** At both sides of every change found in pass 1, a flag that needs the
//!    simulation is computed (the simulation stops at its first contact of the last half).
//!    Between two neighbouring known flags that differ — with only unsimulated points between
//!    them — the contact flag itself is bisected, with simulations.
//!
//! Where the states at both ends of an interval agree, nothing inside is looked at: a band that
//! opens and closes between two equal states without any change of film or stability is not
//! found. Intervals are independent, so each pass runs them in parallel (rayon); every
//! evaluation is deterministic and results are merged in speed order, so the bands are
//! bit-identical on any number of threads.

use rayon::prelude::*;

use crate::error::SweepError;
use crate::film::FilmRegime;

/// Width to which every band end is bisected (docs/model.md §5.3 step 4).
pub const RESOLUTION_RPM: f64 = 1.0;

/// A band of speeds with contact, [from, to] (docs/model.md §5.3 step 4): `from` is the first
/// evaluated speed with contact (within 1 rpm of the true start), `to` the last one (within
/// 1 rpm of the true end), or the highest sweep speed for a band still open there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactBand {
    pub from_rpm: f64,
    pub to_rpm: f64,
}

/// The contact flag as far as it is known without simulating.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactState {
    Known(bool),
    /// Step 3's simulation decides.
    NeedsSimulation,
}

/// What the band search compares between speeds in pass 1: the film state of every gap at
/// equilibrium (plate by plate, lower then upper), whether any plate is unstable, and the
/// contact flag as far as it is known without simulating.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Signature {
    pub regimes: Vec<FilmRegime>,
    pub unstable: bool,
    pub contact: ContactState,
}

/// One evaluated speed of the band search: its signature and its contact flag, once known.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub speed_rpm: f64,
    pub signature: Signature,
    pub contact: Option<bool>,
}

impl Probe {
    /// A probe of pass 1, whose flag is known unless it needs the simulation.
    pub fn new(speed_rpm: f64, signature: Signature) -> Self {
        let contact = match signature.contact {
            ContactState::Known(c) => Some(c),
            ContactState::NeedsSimulation => None,
        };
        Self {
            speed_rpm,
            signature,
            contact,
        }
    }
}

/// How the search evaluates the pack at one speed.
pub trait Prober: Sync {
    /// The signature at `rpm`, without simulating (pass 1).
    fn signature(&self, rpm: f64) -> Result<Signature, SweepError>;
    /// The contact flag at `rpm`, simulating if need be (pass 2).
    fn touches(&self, rpm: f64) -> Result<bool, SweepError>;
}

/// The bands of contact up to the highest of the sorted `grid` speeds (whose contact flags
/// are all known), refining between grid neighbours (module docs).
pub fn contact_bands(grid: &[Probe], prober: &impl Prober) -> Result<Vec<ContactBand>, SweepError> {
    // Pass 1: film and stability changes, and contact where it is known cheaply.
    let refined: Vec<Vec<Probe>> = grid
        .par_windows(2)
        .map(|pair| refine_signature(&pair[0], &pair[1], prober))
        .collect::<Result<_, _>>()?;
    let mut probes: Vec<Probe> = Vec::with_capacity(grid.len());
    for (i, g) in grid.iter().enumerate() {
        probes.push(g.clone());
        if let Some(inner) = refined.get(i) {
            probes.extend(inner.iter().cloned());
        }
    }
    // Pass 2a: flags on both sides of every change.
    let unresolved: Vec<usize> = (0..probes.len())
        .filter(|&i| probes[i].contact.is_none())
        .filter(|&i| {
            let differs = |j: usize| probes[j].signature != probes[i].signature;
            (i > 0 && differs(i - 1)) || (i + 1 < probes.len() && differs(i + 1))
        })
        .collect();
    let flags: Vec<bool> = unresolved
        .par_iter()
        .map(|&i| prober.touches(probes[i].speed_rpm))
        .collect::<Result<_, _>>()?;
    for (&i, flag) in unresolved.iter().zip(flags) {
        probes[i].contact = Some(flag);
    }
    // Pass 2b: the contact flag between neighbouring known flags that differ.
    let known: Vec<(f64, bool)> = probes
        .iter()
        .filter_map(|p| p.contact.map(|c| (p.speed_rpm, c)))
        .collect();
    let inner: Vec<Vec<(f64, bool)>> = known
        .par_windows(2)
        .map(|pair| refine_contact(pair[0], pair[1], prober))
        .collect::<Result<_, _>>()?;
    let mut speeds: Vec<(f64, bool)> = Vec::with_capacity(known.len());
    for (i, k) in known.iter().enumerate() {
        speeds.push(*k);
        if let Some(more) = inner.get(i) {
            speeds.extend(more.iter().copied());
        }
    }
    Ok(bands_of(&speeds))
}

/// Pass 1: the probes strictly between `lo` and `hi`, in ascending speed, from bisecting while
/// the signatures differ and the interval is wider than [`RESOLUTION_RPM`].
fn refine_signature(
    lo: &Probe,
    hi: &Probe,
    prober: &impl Prober,
) -> Result<Vec<Probe>, SweepError> {
    if lo.signature == hi.signature || hi.speed_rpm - lo.speed_rpm <= RESOLUTION_RPM {
        return Ok(Vec::new());
    }
    let speed_rpm = whole_midpoint(lo.speed_rpm, hi.speed_rpm);
    let mid = Probe::new(speed_rpm, prober.signature(speed_rpm)?);
    let (left, right) = rayon::join(
        || refine_signature(lo, &mid, prober),
        || refine_signature(&mid, hi, prober),
    );
    let mut out = left?;
    out.push(mid);
    out.extend(right?);
    Ok(out)
}

/// Pass 2b: the (speed, flag) pairs strictly between `lo` and `hi` from bisecting the contact
/// flag while it differs and the interval is wider than [`RESOLUTION_RPM`].
fn refine_contact(
    lo: (f64, bool),
    hi: (f64, bool),
    prober: &impl Prober,
) -> Result<Vec<(f64, bool)>, SweepError> {
    if lo.1 == hi.1 || hi.0 - lo.0 <= RESOLUTION_RPM {
        return Ok(Vec::new());
    }
    let rpm = whole_midpoint(lo.0, hi.0);
    let mid = (rpm, prober.touches(rpm)?);
    let (left, right) = rayon::join(
        || refine_contact(lo, mid, prober),
        || refine_contact(mid, hi, prober),
    );
    let mut out = left?;
    out.push(mid);
    out.extend(right?);
    Ok(out)
}

/// A whole speed strictly inside (lo, hi), near its middle; `hi − lo > 1`. Probes at whole
/// rpm make band ends whole speeds that a 1 rpm scan would also visit.
fn whole_midpoint(lo: f64, hi: f64) -> f64 {
    let mid = (0.5 * (lo + hi)).floor();
    if mid > lo {
        mid
    } else {
        lo.floor() + 1.0
    }
}

/// Bands from contact flags at ascending speeds: a band opens at a speed with contact after
/// one without (or at the first speed) and closes at the last speed with contact before one
/// without (or at the last speed).
fn bands_of(speeds: &[(f64, bool)]) -> Vec<ContactBand> {
    let mut bands: Vec<ContactBand> = Vec::new();
    let mut open: Option<f64> = None;
    let mut last_contact = f64::NAN;
    for &(rpm, contact) in speeds {
        match (contact, open) {
            (true, None) => open = Some(rpm),
            (false, Some(from)) => {
                bands.push(ContactBand {
                    from_rpm: from,
                    to_rpm: last_contact,
                });
                open = None;
            }
            _ => {}
        }
        if contact {
            last_contact = rpm;
        }
    }
    if let Some(from) = open {
        bands.push(ContactBand {
            from_rpm: from,
            to_rpm: last_contact,
        });
    }
    bands
}

/// The critical rubbing speed n_c, the start of the first band (the lowest speed with contact),
/// and the sustained rubbing speed, the start of the band still open at `top_rpm` (docs/model.md
/// §5.3 step 4); `None` where there is no such band.
pub fn rubbing_speeds(bands: &[ContactBand], top_rpm: f64) -> (Option<f64>, Option<f64>) {
    let critical = bands.first().map(|b| b.from_rpm);
    let sustained = bands
        .last()
        .filter(|b| b.to_rpm == top_rpm)
        .map(|b| b.from_rpm);
    (critical, sustained)
}

/// W_t, the total width of the bands that close below `top_rpm` (docs/model.md §7, the
/// transient-contact guard): the band still open at `top_rpm` is the sustained rubbing, not a
/// transient one.
pub fn transient_width(bands: &[ContactBand], top_rpm: f64) -> f64 {
    // A fold from +0, not `sum()`, whose empty sum is −0.
    bands
        .iter()
        .filter(|b| b.to_rpm < top_rpm)
        .fold(0.0, |w, b| w + (b.to_rpm - b.from_rpm))
}

/// A lower bound of [`transient_width`] from the grid's probes alone, given where the band open
/// at the top starts (`sustained_from_rpm`, the exact sustained rubbing speed; `None` when the top
/// does not touch). Between two neighbouring grid speeds that both touch and have the same
/// signature the search refines nothing (neither pass looks inside), so that interval lies in
/// one band of the result; when it lies below the sustained band's start, that band is another
/// one, which closes below the top: a transient band. The bound sums those intervals; a pair
/// whose signatures differ may hide a gap and is left out. The grid may be a prefix of the
/// sweep's (sorted), so that a scan can stop as soon as the bound decides.
pub fn transient_width_at_least(grid: &[Probe], sustained_from_rpm: Option<f64>) -> f64 {
    let below = sustained_from_rpm.unwrap_or(f64::INFINITY);
    let touches = |p: &Probe| p.contact == Some(true);
    grid.windows(2)
        .filter(|pair| {
            let (a, b) = (&pair[0], &pair[1]);
            touches(a) && touches(b) && a.signature == b.signature && b.speed_rpm < below
        })
        .fold(0.0, |w, pair| w + (pair[1].speed_rpm - pair[0].speed_rpm))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A synthetic pack: contact on [619.3, 626.2] (a fold band of unstable points whose flag
    /// needs the simulation, where the film state also changes at 626.6) and from 3277.4 on
    /// (known without simulating). It counts what it is asked.
    struct Synthetic {
        signatures: AtomicUsize,
        simulations: AtomicUsize,
    }

    impl Synthetic {
        fn new() -> Self {
            Self {
                signatures: AtomicUsize::new(0),
                simulations: AtomicUsize::new(0),
            }
        }

        fn unstable(rpm: f64) -> bool {
            (619.3..=626.2).contains(&rpm)
        }
    }

    impl Prober for Synthetic {
        fn signature(&self, rpm: f64) -> Result<Signature, SweepError> {
            self.signatures.fetch_add(1, Ordering::Relaxed);
            let unstable = Self::unstable(rpm);
            Ok(Signature {
                regimes: vec![if rpm < 626.6 {
                    FilmRegime::Ruptured
                } else {
                    FilmRegime::Aerated
                }],
                unstable,
                contact: if unstable {
                    ContactState::NeedsSimulation
                } else {
                    ContactState::Known(rpm >= 3277.4)
                },
            })
        }

        fn touches(&self, rpm: f64) -> Result<bool, SweepError> {
            self.simulations.fetch_add(1, Ordering::Relaxed);
            Ok(Self::unstable(rpm) || rpm >= 3277.4)
        }
    }

    fn grid(p: &Synthetic) -> Vec<Probe> {
        (1..=60)
            .map(|k| {
                let rpm = 100.0 * k as f64;
                let mut probe = Probe::new(rpm, p.signature(rpm).unwrap());
                probe.contact = Some(p.touches(rpm).unwrap());
                probe
            })
            .collect()
    }

    #[test]
    fn bands_are_read_from_contact_flags_in_speed_order() {
        let f = |v: &[(f64, bool)]| bands_of(v);
        assert!(f(&[(1.0, false), (2.0, false)]).is_empty());
        assert_eq!(
            f(&[(1.0, true), (2.0, true), (3.0, false), (4.0, true)]),
            vec![
                ContactBand {
                    from_rpm: 1.0,
                    to_rpm: 2.0
                },
                ContactBand {
                    from_rpm: 4.0,
                    to_rpm: 4.0
                }
            ]
        );
        let bands = f(&[
            (1.0, false),
            (2.0, true),
            (3.0, false),
            (5.0, true),
            (6.0, true),
        ]);
        assert_eq!(rubbing_speeds(&bands, 6.0), (Some(2.0), Some(5.0)));
        assert_eq!(rubbing_speeds(&bands, 7.0), (Some(2.0), None));
        assert_eq!(rubbing_speeds(&[], 6.0), (None, None));
    }

    #[test]
    fn fold_bands_between_grid_speeds_are_found_with_few_simulations() {
        let p = Synthetic::new();
        let grid = grid(&p);
        p.signatures.store(0, Ordering::Relaxed);
        p.simulations.store(0, Ordering::Relaxed);
        let bands = contact_bands(&grid, &p).unwrap();
        // The whole speeds a 1 rpm scan would report: 620–626 and from 3278.
        assert_eq!(
            bands,
            vec![
                ContactBand {
                    from_rpm: 620.0,
                    to_rpm: 626.0
                },
                ContactBand {
                    from_rpm: 3278.0,
                    to_rpm: 6000.0
                }
            ]
        );
        assert_eq!(rubbing_speeds(&bands, 6000.0), (Some(620.0), Some(3278.0)));
        // Bisection, not a scan; and only the fold band's two ends are simulated.
        assert!(p.signatures.load(Ordering::Relaxed) <= 30);
        assert_eq!(p.simulations.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn a_flag_change_inside_a_run_of_simulated_points_is_bisected() {
        // Unstable on [400, 700] everywhere, but only [530, 700] reaches contact in the
        // simulation: pass 1 sees one run of unsimulated points between the grid speed 500
        // (no contact) and the run's end (contact); pass 2 finds where contact starts.
        struct Slow;
        impl Prober for Slow {
            fn signature(&self, rpm: f64) -> Result<Signature, SweepError> {
                let unstable = (400.0..=700.0).contains(&rpm);
                Ok(Signature {
                    regimes: vec![FilmRegime::Ruptured],
                    unstable,
                    contact: if unstable {
                        ContactState::NeedsSimulation
                    } else {
                        ContactState::Known(false)
                    },
                })
            }
            fn touches(&self, rpm: f64) -> Result<bool, SweepError> {
                Ok((530.0..=700.0).contains(&rpm))
            }
        }
        let grid: Vec<Probe> = [300.0, 500.0, 800.0]
            .iter()
            .map(|&rpm| {
                let mut p = Probe::new(rpm, Slow.signature(rpm).unwrap());
                p.contact = Some(Slow.touches(rpm).unwrap());
                p
            })
            .collect();
        let bands = contact_bands(&grid, &Slow).unwrap();
        assert_eq!(
            bands,
            vec![ContactBand {
                from_rpm: 530.0,
                to_rpm: 700.0
            }]
        );
    }

    #[test]
    fn midpoints_are_whole_and_strictly_inside() {
        for (lo, hi) in [
            (600.0, 700.0),
            (619.0, 621.0),
            (0.5, 1.6),
            (99.9, 101.0),
            (1.2, 2.3),
        ] {
            let m = whole_midpoint(lo, hi);
            assert!(m > lo && m < hi && m.fract() == 0.0, "{lo} {hi} → {m}");
        }
    }

    #[test]
    fn equal_states_at_both_ends_are_not_refined() {
        struct Never;
        impl Prober for Never {
            fn signature(&self, _: f64) -> Result<Signature, SweepError> {
                panic!("must not be probed")
            }
            fn touches(&self, _: f64) -> Result<bool, SweepError> {
                panic!("must not be simulated")
            }
        }
        let state = Signature {
            regimes: vec![FilmRegime::Aerated],
            unstable: false,
            contact: ContactState::Known(true),
        };
        let grid = [Probe::new(100.0, state.clone()), Probe::new(200.0, state)];
        assert_eq!(
            contact_bands(&grid, &Never).unwrap(),
            vec![ContactBand {
                from_rpm: 100.0,
                to_rpm: 200.0
            }]
        );
    }

    #[test]
    fn the_width_bound_counts_only_what_no_refinement_can_split() {
        let probe = |rpm: f64, contact: bool, regime: FilmRegime| Probe {
            speed_rpm: rpm,
            signature: Signature {
                regimes: vec![regime],
                unstable: contact,
                contact: ContactState::NeedsSimulation,
            },
            contact: Some(contact),
        };
        use FilmRegime::{Aerated, Ruptured};
        let grid = [
            probe(900.0, false, Ruptured),
            probe(1000.0, true, Ruptured),
            probe(1100.0, true, Ruptured),
            probe(1200.0, true, Ruptured),
            // A change of film state inside the band: refinement may find a gap there.
            probe(1300.0, true, Aerated),
            probe(1400.0, false, Aerated),
            // The band open at the top is the sustained rubbing, not transient.
            probe(4800.0, true, Aerated),
            probe(4900.0, true, Aerated),
            probe(5000.0, true, Aerated),
        ];
        // The sustained band starts at 4711 rpm (the top-down search's exact answer).
        assert_eq!(transient_width_at_least(&grid, Some(4711.0)), 200.0);
        // A prefix already bounds it, before the band has closed on the grid.
        assert_eq!(transient_width_at_least(&grid[..3], Some(4711.0)), 100.0);
        let bands = [
            ContactBand {
                from_rpm: 961.0,
                to_rpm: 1249.0,
            },
            ContactBand {
                from_rpm: 1262.0,
                to_rpm: 1340.0,
            },
            ContactBand {
                from_rpm: 4711.0,
                to_rpm: 5000.0,
            },
        ];
        // What a refinement could make of that grid, with a gap at the film-state change.
        assert_eq!(transient_width(&bands, 5000.0), 288.0 + 78.0);
        assert!(transient_width_at_least(&grid, Some(4711.0)) <= transient_width(&bands, 5000.0));
        // No transient band is +0 rpm, not −0 (which JSON would print as -0.0).
        assert!(transient_width(&bands[2..], 5000.0).is_sign_positive());
    }
}
