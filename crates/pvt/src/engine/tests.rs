//! Unit tests of the engine's steps and of its settings check, on small constructed cases
//! with expectations worked out by hand.

use super::*;
use crate::Error;

fn config() -> EngineConfig {
    EngineConfig::new(
        vec![Constellation::Gps],
        Combination::IonoFree,
        Weighting::Propagated,
    )
}

fn line(sigma_m: f64) -> Line {
    Line {
        clock_group: 0,
        sat_pos_ecef_m: [2.0e7, 0.0, 0.0],
        range_m: 2.0e7,
        sigma_m,
    }
}

#[test]
fn the_defaults_validate_and_each_bad_setting_is_named() {
    assert_eq!(config().validate(), Ok(()));
    let mut c = config();
    c.smoothing_s = 0.0;
    assert_eq!(c.validate(), Err(Error::Smoothing { smoothing_s: 0.0 }));
    assert_eq!(
        c.validate().map_err(|e| e.to_string()),
        Err("invalid setting: smoothing time 0 s".to_string())
    );
    let refused = |edit: &dyn Fn(&mut EngineConfig)| {
        let mut c = config();
        edit(&mut c);
        match c.validate() {
            Err(Error::Setting { setting, .. }) => setting,
            other => panic!("{other:?}"),
        }
    };
    assert_eq!(
        refused(&|c| c.elevation_mask_deg = 91.0),
        "elevation_mask_deg"
    );
    assert_eq!(
        refused(&|c| c.elevation_mask_deg = f64::NAN),
        "elevation_mask_deg"
    );
    assert_eq!(
        refused(&|c| c.tropo_zenith_sigma_m = -0.1),
        "tropo_zenith_sigma_m"
    );
    assert_eq!(
        refused(&|c| c.iono_residual_share = f64::INFINITY),
        "iono_residual_share"
    );
    assert_eq!(refused(&|c| c.sigma_phase_m = -1e-3), "sigma_phase_m");
    assert_eq!(refused(&|c| c.solver.k_h = 0.0), "solver.k_h");
    assert_eq!(refused(&|c| c.solver.k_v = -5.33), "solver.k_v");
    assert_eq!(
        refused(&|c| c.solver.p_false_alarm = Some(1.0)),
        "solver.p_false_alarm"
    );
    assert_eq!(refused(&|c| c.sis.set(Constellation::BeiDou, -1.0)), "sis");
    // Edges that are valid: detection off, a mask below the horizon, zero residual terms.
    let mut c = config();
    c.solver.p_false_alarm = None;
    c.elevation_mask_deg = -5.0;
    c.tropo_zenith_sigma_m = 0.0;
    c.sis.set(Constellation::Gps, 0.0);
    assert_eq!(c.validate(), Ok(()));
    let e = refused_message(|c| c.solver.k_h = 0.0);
    assert_eq!(e, "invalid setting: solver.k_h 0 is not within (0, inf)");
}

fn refused_message(edit: impl Fn(&mut EngineConfig)) -> String {
    let mut c = config();
    edit(&mut c);
    c.validate().expect_err("refused").to_string()
}

/// `Engine::new` refuses a bad setting before it looks at the header or the table.
#[test]
fn engine_new_refuses_what_validate_refuses() {
    let header = ObsHeader::new_v3();
    let store = EphemerisStore::new();
    let table = CalibrationTable::builtin_default();
    let mut c = config();
    c.solver.k_v = f64::NAN;
    let err = Engine::new(&header, &store, &table, c).err();
    assert!(
        matches!(
            err,
            Some(Error::Setting {
                setting: "solver.k_v",
                ..
            })
        ),
        "{err:?}"
    );
    // A valid setting gets as far as the header, which has no GPS codes.
    let err = Engine::new(&header, &store, &table, config()).err();
    assert!(
        matches!(err, Some(Error::NoSignals { system: 'G', .. })),
        "{err:?}"
    );
}

/// σ budget in quadrature: propagated 0.3 m and a base variance of 0.16 m² (σ_SIS 0.4 m)
/// give 0.5 m (3-4-5); elevation-only weighting waits for convergence and then uses the
/// direct σ 1.2 m: √(1.44 + 0.16) = √1.6.
#[test]
fn line_sigmas_add_the_terms_in_quadrature() {
    let (model, weight) = line_sigmas(Weighting::Propagated, 0.3, 0.16, Some(1.2), false);
    assert!((model - 0.5).abs() < 1e-15);
    assert_eq!(weight, Some(model));
    assert_eq!(
        line_sigmas(Weighting::Equal, 0.3, 0.16, None, false),
        (model, Some(model))
    );
    assert_eq!(
        line_sigmas(Weighting::Elevation, 0.3, 0.16, Some(1.2), false).1,
        None
    );
    assert_eq!(
        line_sigmas(Weighting::Elevation, 0.3, 0.16, None, true).1,
        None
    );
    let w = line_sigmas(Weighting::Elevation, 0.3, 0.16, Some(1.2), true).1;
    assert!((w.expect("converged") - 1.6f64.sqrt()).abs() < 1e-15);
}

/// Klobuchar gives the L1 delay: on L1 the factor is 1, on L5 (1575.42 / 1176.45)² =
/// 1.793 270 (the ionosphere scales with 1/f²); none for iono-free.
#[test]
fn klobuchar_scale_is_the_squared_frequency_ratio() {
    assert_eq!(klobuchar_scale(Combination::Single, 1_575.42e6), Some(1.0));
    let l5 = klobuchar_scale(Combination::DivergenceFree, 1_176.45e6).expect("scaled");
    assert!((l5 - 1.793_270).abs() < 1e-6, "{l5}");
    assert_eq!(klobuchar_scale(Combination::IonoFree, 1_176.45e6), None);
}

/// Equal weighting: model σ 3 m and 4 m give both lines the RMS √((9 + 16)/2) = 3.5355 m,
/// and the model σ are handed on unchanged for the sandwich; other modes keep the lines.
#[test]
fn equal_weighting_gives_every_line_the_rms_sigma() {
    let lines = [(line(7.0), 3.0), (line(8.0), 4.0)];
    let (solver, model) = solver_lines(Weighting::Equal, &lines);
    let rms = 12.5f64.sqrt();
    assert!(solver.iter().all(|l| (l.sigma_m - rms).abs() < 1e-15));
    assert_eq!(model, vec![3.0, 4.0]);
    let (solver, _) = solver_lines(Weighting::Propagated, &lines);
    assert_eq!(
        solver.iter().map(|l| l.sigma_m).collect::<Vec<_>>(),
        vec![7.0, 8.0]
    );
    assert!(solver_lines(Weighting::Equal, &[]).0.is_empty());
}

/// Five unknowns and three lines: with two satellites lacking an ephemeris the epoch is
/// "no ephemeris" (3 + 2 lines would have sufficed); with one (3 + 1 < 5) or none missing,
/// or another failure, it is the solver's.
#[test]
fn missing_ephemerides_are_the_reason_only_when_they_would_have_sufficed() {
    let few = || Err(SolveError::TooFewSatellites { n: 3, unknowns: 5 });
    assert!(matches!(
        epoch_status(few(), 2),
        (EpochStatus::NoEphemeris { missing: 2 }, None)
    ));
    assert!(matches!(
        epoch_status(few(), 1),
        (
            EpochStatus::Failed(SolveError::TooFewSatellites { .. }),
            None
        )
    ));
    assert!(matches!(
        epoch_status(few(), 0),
        (EpochStatus::Failed(_), None)
    ));
    assert!(matches!(
        epoch_status(Err(SolveError::SingularGeometry), 3),
        (EpochStatus::Failed(SolveError::SingularGeometry), None)
    ));
}

/// A new line of sight's filter: the combination's variant, the run's T and interval.
#[test]
fn smoother_config_follows_the_combination_and_the_run() {
    let mut c = config();
    c.smoothing_s = 60.0;
    c.sigma_phase_m = 0.003;
    let cfg = smoother_config(&c, Combination::IonoFree, None, Some(30.0));
    assert_eq!(cfg.variant, Variant::IonoFree);
    assert_eq!(cfg.hatch.smoothing_s(), 60.0);
    assert_eq!(cfg.hatch.nominal_dt_s(), Some(30.0));
    assert_eq!(cfg.sigma_phase_m, 0.003);
    let cfg = smoother_config(&c, Combination::Single, None, None);
    assert_eq!(cfg.variant, Variant::SingleFrequency);
    assert_eq!(cfg.hatch.nominal_dt_s(), None);
    assert_eq!(
        smoother_config(&c, Combination::DivergenceFree, None, None).variant,
        Variant::DivergenceFree
    );
}
