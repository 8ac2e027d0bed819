//! Reset rules of the line-of-sight filter, each visible to the caller with its reason.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use smooth::{
    Error, FrequencyPair, LineOfSight, Observation, ResetReason, SmootherConfig, Variant, C_M_PER_S,
};
use stochastic::ModelParams;

const NS: i64 = 1_000_000_000;

fn model() -> ModelParams {
    ModelParams::new(0.3, 0.2, 60.0, 0.05).expect("valid")
}

fn dual_config() -> SmootherConfig {
    let mut config = SmootherConfig::default();
    config.variant = Variant::DivergenceFree;
    config.pair = Some(FrequencyPair::GPS_L1_L2);
    config
}

/// Dual-frequency observations at 30 s with a fast ionosphere (geometry-free first difference
/// ≈ 0.2 m per epoch, far above the 5 cm threshold), 0.3 m code and 2 mm phase noise;
/// `slip(i)` adds (n1, n2) cycles to the phases from epoch i on.
fn dual_arc(n: usize, slip: impl Fn(usize) -> (f64, f64)) -> Vec<(i64, Observation)> {
    let pair = FrequencyPair::GPS_L1_L2;
    let g = pair.gamma();
    let (lambda1, lambda2) = (C_M_PER_S / pair.f1_hz(), C_M_PER_S / pair.f2_hz());
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let code = Normal::new(0.0, 0.3).expect("valid σ");
    let phase = Normal::new(0.0, 0.002).expect("valid σ");
    (0..n)
        .map(|i| {
            let t = 30.0 * i as f64;
            let rho = 2.4e7 - 300.0 * t;
            let iono = 4.0 + 0.0103 * t + 1e-7 * t * t;
            let (n1, n2) = slip(i);
            let obs = Observation::dual(
                rho + iono + code.sample(&mut rng),
                rho + g * iono + code.sample(&mut rng),
                rho - iono + 5.0 + n1 * lambda1 + phase.sample(&mut rng),
                rho - g * iono - 2.0 + n2 * lambda2 + phase.sample(&mut rng),
            );
            (i as i64 * 30 * NS, obs)
        })
        .collect()
}

fn resets(config: SmootherConfig, arc: &[(i64, Observation)]) -> Vec<(usize, ResetReason)> {
    let mut los = LineOfSight::new(config).expect("valid configuration");
    let mut out = Vec::new();
    for (i, (t, obs)) in arc.iter().enumerate() {
        let s = los.update(*t, obs, 0.3, &model()).expect("valid input");
        if let Some(r) = s.reset {
            out.push((i, r));
        }
    }
    out
}

#[test]
fn fast_ionosphere_does_not_trip_the_extrapolated_geometry_free_test() {
    let arc = dual_arc(240, |_| (0.0, 0.0));
    let pair = FrequencyPair::GPS_L1_L2;
    let first_diff_alarms = arc
        .windows(2)
        .filter(|w| {
            let gf = |o: &Observation| {
                pair.geometry_free(o.phase1_m.expect("phase"), o.phase2_m.expect("phase"))
            };
            (gf(&w[1].1) - gf(&w[0].1)).abs() > SmootherConfig::default().slips.gf_threshold_m
        })
        .count();
    assert_eq!(
        first_diff_alarms, 239,
        "a first-difference test would fire at every epoch"
    );
    assert_eq!(resets(dual_config(), &arc), vec![(0, ResetReason::Start)]);
}

#[test]
fn one_cycle_l1_slip_is_found_by_geometry_free() {
    let arc = dual_arc(240, |i| if i >= 100 { (1.0, 0.0) } else { (0.0, 0.0) });
    let r = resets(dual_config(), &arc);
    assert_eq!(r.len(), 2, "{r:?}");
    assert_eq!(r[0], (0, ResetReason::Start));
    match r[1] {
        (100, ResetReason::GeometryFree { jump_m }) => assert!((jump_m - 0.19).abs() < 0.02),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn geometry_free_invisible_slip_is_found_by_melbourne_wubbena() {
    // 77 L1 cycles and 60 L2 cycles: 77 λ1 = 60 λ2 exactly, the geometry-free phase does not
    // move; the wide lane jumps 17 cycles (14.7 m).
    let arc = dual_arc(240, |i| if i >= 150 { (77.0, 60.0) } else { (0.0, 0.0) });
    let r = resets(dual_config(), &arc);
    assert_eq!(r.len(), 2, "{r:?}");
    match r[1] {
        (150, ResetReason::MelbourneWubbena { jump_m }) => assert!((jump_m - 14.65).abs() < 1.0),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn single_frequency_resets_on_lli_gap_missing_phase_code_carrier_and_request() {
    let mut los = LineOfSight::new(SmootherConfig::default()).expect("valid");
    let m = model();
    let mut t = 0i64;
    // Advance by `dt` s; carrier ambiguity `amb` (m); `lli`; `phase` present or not.
    let mut step = |los: &mut LineOfSight, dt: i64, amb: f64, lli: bool, phase: bool| {
        t += dt;
        let rho = 2.0e7 + 100.0 * t as f64;
        let mut o = Observation::single(rho, rho + amb);
        o.lli = lli;
        if !phase {
            o.phase1_m = None;
        }
        (los.update(t * NS, &o, 0.8, &m).expect("valid input"), rho)
    };
    assert_eq!(
        step(&mut los, 0, 1.0, false, true).0.reset,
        Some(ResetReason::Start)
    );
    for _ in 0..9 {
        assert_eq!(step(&mut los, 1, 1.0, false, true).0.reset, None);
    }
    // A 30 s gap is bridged (limit 40 s): k counts on, time since reset includes the gap.
    let s = step(&mut los, 30, 1.0, false, true).0;
    assert_eq!((s.reset, s.k, s.since_reset_s), (None, 11, 39.0));
    let s = step(&mut los, 41, 1.0, false, true).0;
    assert_eq!(s.reset, Some(ResetReason::Gap { gap_s: 41.0 }));
    assert_eq!((s.k, s.since_reset_s), (1, 0.0));
    let s = step(&mut los, 1, 1.0, true, true).0;
    assert_eq!(s.reset, Some(ResetReason::LossOfLock));
    // Missing phase: the raw code with its raw σ, then a fresh start.
    let (s, rho) = step(&mut los, 1, 1.0, false, false);
    assert_eq!(
        (s.reset, s.k, s.range_m),
        (Some(ResetReason::MissingPhase), 1, rho)
    );
    assert!((s.sigma_m - m.total_variance_m2().sqrt()).abs() < 1e-15);
    assert_eq!(
        step(&mut los, 1, 1.0, false, true).0.reset,
        Some(ResetReason::Start)
    );
    assert_eq!(step(&mut los, 1, 1.0, false, true).0.k, 2);
    // A 100 m carrier jump without LLI: the code-carrier test.
    match step(&mut los, 1, 101.0, false, true).0.reset {
        Some(ResetReason::CodeCarrier { jump_m }) => assert!((jump_m - 100.0).abs() < 1e-6),
        other => panic!("unexpected {other:?}"),
    }
    los.request_reset();
    let s = step(&mut los, 1, 101.0, false, true).0;
    assert_eq!(s.reset, Some(ResetReason::Requested));
    assert!(matches!(
        los.last_reset(),
        Some((_, ResetReason::Requested))
    ));
    assert_eq!(step(&mut los, 1, 101.0, false, true).0.reset, None);
}

#[test]
fn bad_input_is_a_typed_error_and_leaves_the_state() {
    let m = model();
    let mut los = LineOfSight::new(SmootherConfig::default()).expect("valid");
    let o = Observation::single(2e7, 2e7 + 3.0);
    los.update(10 * NS, &o, 0.5, &m).expect("first epoch");
    assert!(matches!(
        los.update(10 * NS, &o, 0.5, &m),
        Err(Error::TimeNotIncreasing { .. })
    ));
    let nan = Observation::single(f64::NAN, 2e7);
    assert!(matches!(
        los.update(11 * NS, &nan, 0.5, &m),
        Err(Error::NonFinite { .. })
    ));
    assert_eq!(los.update(11 * NS, &o, 0.5, &m).expect("continues").k, 2);

    let mut iono_free = SmootherConfig::default();
    iono_free.variant = Variant::IonoFree;
    iono_free.pair = Some(FrequencyPair::GPS_L1_L2);
    let mut los = LineOfSight::new(iono_free).expect("valid");
    assert!(matches!(
        los.update(0, &o, 0.5, &m),
        Err(Error::MissingObservable { what: "code2_m" })
    ));
    let mut no_pair = SmootherConfig::default();
    no_pair.variant = Variant::DivergenceFree;
    assert!(matches!(
        LineOfSight::new(no_pair),
        Err(Error::MissingFrequencyPair { .. })
    ));
    let mut bad = SmootherConfig::default();
    bad.slips.max_gap_s = -1.0;
    assert!(LineOfSight::new(bad).is_err());
    bad = SmootherConfig::default();
    bad.sigma_phase_m = -0.1;
    assert!(LineOfSight::new(bad).is_err());

    // Extreme times: no overflow panic, a gap reset, finite outputs.
    let mut los = LineOfSight::new(SmootherConfig::default()).expect("valid");
    los.update(i64::MIN, &o, 0.5, &m).expect("first epoch");
    let s = los.update(i64::MAX, &o, 0.5, &m).expect("later epoch");
    assert!(matches!(s.reset, Some(ResetReason::Gap { .. })));
    assert!(s.sigma_m.is_finite() && s.range_m.is_finite());
}

/// A 30 s dual-frequency arc with a quiet ionosphere (geometry-free change ≈ 3 mm per epoch),
/// the loss-of-lock flag set on epochs `flagged`, and `slip(i)` cycles added from epoch i on.
fn quiet_flagged_arc(
    n: usize,
    flagged: std::ops::Range<usize>,
    slip: impl Fn(usize) -> (f64, f64),
) -> Vec<(i64, Observation)> {
    let pair = FrequencyPair::GPS_L1_L2;
    let g = pair.gamma();
    let (lambda1, lambda2) = (C_M_PER_S / pair.f1_hz(), C_M_PER_S / pair.f2_hz());
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let code = Normal::new(0.0, 0.3).expect("valid σ");
    let phase = Normal::new(0.0, 0.002).expect("valid σ");
    (0..n)
        .map(|i| {
            let t = 30.0 * i as f64;
            let rho = 2.2e7 + 250.0 * t;
            let iono = 3.0 + 0.0002 * t;
            let (n1, n2) = slip(i);
            let mut obs = Observation::dual(
                rho + iono + code.sample(&mut rng),
                rho + g * iono + code.sample(&mut rng),
                rho - iono + 1.0 + n1 * lambda1 + phase.sample(&mut rng),
                rho - g * iono + 3.0 + n2 * lambda2 + phase.sample(&mut rng),
            );
            if flagged.contains(&i) {
                obs = obs.with_lli();
            }
            (i as i64 * 30 * NS, obs)
        })
        .collect()
}

fn with_lli_rule(mut config: SmootherConfig, rule: smooth::LliRule) -> SmootherConfig {
    config.slips.lli = rule;
    config
}

#[test]
fn a_flag_repeated_on_every_epoch_restarts_once_unless_the_slip_tests_see_a_jump() {
    let none = |_: usize| (0.0, 0.0);
    let arc = quiet_flagged_arc(60, 5..50, none);
    let first = with_lli_rule(dual_config(), smooth::LliRule::FirstOfRun);
    assert_eq!(
        resets(first, &arc),
        vec![(0, ResetReason::Start), (5, ResetReason::LossOfLock)]
    );
    // The same arc under every-flag: each flagged epoch restarts.
    let every = with_lli_rule(dual_config(), smooth::LliRule::EveryFlag);
    let r = resets(every, &arc);
    assert_eq!(r.len(), 1 + 45);
    assert!(r[1..]
        .iter()
        .all(|&(_, why)| why == ResetReason::LossOfLock));
    // One L1 cycle inside the flagged run, and one right after its first (restarting) flag,
    // where only the difference test can run: both restart.
    for at in [20, 6] {
        let slipped =
            quiet_flagged_arc(60, 5..50, |i| if i >= at { (1.0, 0.0) } else { (0.0, 0.0) });
        let r = resets(first, &slipped);
        assert_eq!(r.len(), 3, "slip at {at}: {r:?}");
        assert_eq!(r[2].0, at);
        assert!(matches!(r[2].1, ResetReason::GeometryFree { .. }), "{r:?}");
    }
    // The filter reports each overruled flag.
    let mut los = LineOfSight::new(first).expect("valid configuration");
    let overruled = arc
        .iter()
        .filter(|(t, o)| {
            los.update(*t, o, 0.3, &model())
                .expect("valid")
                .lli_overruled
        })
        .count();
    assert_eq!(overruled, 44);
}

#[test]
fn a_repeated_flag_without_the_second_phase_always_restarts() {
    let arc: Vec<(i64, Observation)> = quiet_flagged_arc(20, 5..15, |_| (0.0, 0.0))
        .into_iter()
        .map(|(t, mut o)| {
            o.phase2_m = None;
            (t, o)
        })
        .collect();
    let mut config = SmootherConfig::default();
    config.pair = Some(FrequencyPair::GPS_L1_L2);
    let r = resets(with_lli_rule(config, smooth::LliRule::FirstOfRun), &arc);
    assert_eq!(r.len(), 1 + 10, "{r:?}");
}
