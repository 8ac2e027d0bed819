//! Reset rules: loss of lock, gaps, missing phase, cycle slips (geometry-free extrapolation and
//! Melbourne-Wübbena jump tests) and code-minus-carrier jumps (ALGORITHM.md §1).

use crate::error::{non_negative, positive, Error};

/// Why a filter restarted (k := 1). Carried by every output whose epoch was a reset.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ResetReason {
    /// No state to continue from: the first epoch of the line of sight, or the first epoch
    /// with a phase after epochs without one.
    Start,
    /// The caller asked for it ([`crate::LineOfSight::request_reset`]).
    Requested,
    /// The receiver's loss-of-lock indicator was set.
    LossOfLock,
    /// The time since the previous epoch exceeded [`SlipConfig::max_gap_s`].
    Gap {
        /// Length of the gap (s).
        gap_s: f64,
    },
    /// The phase the variant needs is absent: the epoch's output is the raw code.
    MissingPhase,
    /// Geometry-free phase departed from the linear extrapolation of its two previous values.
    GeometryFree {
        /// |L_GF - extrapolation| (m).
        jump_m: f64,
    },
    /// Melbourne-Wübbena value departed from its running arc mean.
    MelbourneWubbena {
        /// |MW - running mean| (m).
        jump_m: f64,
    },
    /// Code minus carrier-predicted range, |R_k - (R̂_{k-1} + Φ_k - Φ_{k-1})|, too large.
    CodeCarrier {
        /// The jump (m).
        jump_m: f64,
    },
}

/// Thresholds of the reset rules. Plain values; checked by [`SlipConfig::validate`] (called by
/// [`crate::LineOfSight::new`]). `#[non_exhaustive]`: start from `SlipConfig::default()` and
/// assign the fields to change.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SlipConfig {
    /// Largest gap between epochs that does not reset (s). Default 40 s: passes 30 s data with
    /// no epoch missing, resets on a missing 30 s epoch (60 s), and at 1 Hz bridges short
    /// outages over which the linear geometry-free extrapolation still holds to millimetres.
    pub max_gap_s: f64,
    /// Geometry-free test threshold (m) on |L_GF,k - linear extrapolation of L_GF,k-2, L_GF,k-1|.
    /// Default 0.05 m: a quarter of an L1 cycle, ~10× the geometry-free phase noise, well above
    /// the ionospheric curvature over 30 s in normal conditions (a first difference would have to
    /// absorb the ionospheric *rate*, decimetres at low elevation: ALGORITHM.md §4). A one-cycle
    /// slip moves L_GF by λ1 = 0.19 m or λ2 = 0.24 m.
    pub gf_threshold_m: f64,
    /// Melbourne-Wübbena test: slip when |MW - running mean| > k σ, σ the running σ of the arc
    /// (floored by [`SlipConfig::mw_sigma_floor_m`]). Default 5: a false alarm rate of ~6e-7 per
    /// epoch for Gaussian noise.
    pub mw_k_sigma: f64,
    /// Floor of the MW σ (m). Default 0.35 m (≈ 0.4 wide-lane cycles at L1/L2): the narrow-lane
    /// code noise of a good receiver; with k = 5 the smallest detected jump is ~2 wide-lane
    /// cycles. Single-cycle slips are left to the geometry-free test.
    pub mw_sigma_floor_m: f64,
    /// Code-carrier test threshold (m) on the innovation R_k - (R̂_{k-1} + Φ_k - Φ_{k-1}).
    /// Default 15 m: above 5σ of iono-free code noise at low elevation (≈ 3 m) plus the
    /// ionospheric divergence of one 30 s step; catches gross slips the single-frequency filter
    /// cannot see otherwise (its only slip test besides the LLI).
    pub cmc_threshold_m: f64,
    /// What a loss-of-lock flag on consecutive epochs means ([`LliRule`]).
    pub lli: LliRule,
}

/// How the receiver's loss-of-lock indicator (RINEX LLI bit 0) resets a filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LliRule {
    /// Every flagged epoch restarts the filter.
    EveryFlag,
    /// The first flagged epoch of a run restarts the filter; a flag on the epoch right after a
    /// flagged one restarts it only when the dual-frequency slip tests (geometry-free and
    /// Melbourne-Wübbena, both needed) see a jump or cannot run. Some converters set the flag on
    /// every epoch of long arcs (BNC writing RINEX from RTCM lock-time indicators that no longer
    /// increase once saturated): under [`LliRule::EveryFlag`] those arcs are never smoothed.
    /// A flag without the second frequency's phase always restarts.
    #[default]
    FirstOfRun,
}

impl LliRule {
    /// Every rule.
    pub const ALL: [LliRule; 2] = [LliRule::FirstOfRun, LliRule::EveryFlag];

    /// The rule of a command-line name ([`LliRule::name`]).
    pub fn from_name(name: &str) -> Option<LliRule> {
        LliRule::ALL.into_iter().find(|r| r.name() == name)
    }

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            LliRule::EveryFlag => "every-flag",
            LliRule::FirstOfRun => "first-of-run",
        }
    }
}

impl Default for SlipConfig {
    fn default() -> Self {
        SlipConfig {
            max_gap_s: 40.0,
            gf_threshold_m: 0.05,
            mw_k_sigma: 5.0,
            mw_sigma_floor_m: 0.35,
            cmc_threshold_m: 15.0,
            lli: LliRule::FirstOfRun,
        }
    }
}

impl SlipConfig {
    /// Every threshold finite and > 0 (the σ floor ≥ 0).
    pub fn validate(&self) -> Result<(), Error> {
        positive("max_gap_s", self.max_gap_s)?;
        positive("gf_threshold_m", self.gf_threshold_m)?;
        positive("mw_k_sigma", self.mw_k_sigma)?;
        non_negative("mw_sigma_floor_m", self.mw_sigma_floor_m)?;
        positive("cmc_threshold_m", self.cmc_threshold_m)?;
        Ok(())
    }
}

/// Geometry-free and Melbourne-Wübbena history of one arc.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct SlipDetector {
    /// Previous geometry-free values (older, newer) with their times (ns); count valid.
    gf: [(i64, f64); 2],
    gf_count: u8,
    /// Welford running mean / sum of squares of MW over the arc.
    mw_n: u32,
    mw_mean: f64,
    mw_m2: f64,
}

impl SlipDetector {
    /// Starts a new arc with the values of the reset epoch.
    #[inline(always)]
    pub(crate) fn restart(&mut self, t_ns: i64, gf_m: Option<f64>, mw_m: Option<f64>) {
        *self = SlipDetector::default();
        self.push(t_ns, gf_m, mw_m);
    }

    /// Tests the epoch's values against the arc (no state change).
    #[inline(always)]
    pub(crate) fn test(
        &self,
        config: &SlipConfig,
        t_ns: i64,
        gf_m: Option<f64>,
        mw_m: Option<f64>,
        flagged: bool,
    ) -> Option<ResetReason> {
        if let Some(gf) = gf_m {
            if flagged && self.gf_count == 1 {
                // A repeated loss-of-lock flag right after a restart: only one previous value,
                // so the test is on the difference (the ionospheric change over one interval,
                // millimetres at 30 s in normal conditions, is inside the threshold).
                let jump_m = (gf - self.gf[1].1).abs();
                if jump_m > config.gf_threshold_m {
                    return Some(ResetReason::GeometryFree { jump_m });
                }
            } else if self.gf_count >= 2 {
                let (t1, g1) = self.gf[0];
                let (t2, g2) = self.gf[1];
                let span = t2.saturating_sub(t1) as f64;
                let pred = g2 + (g2 - g1) * (t_ns.saturating_sub(t2) as f64 / span);
                let jump_m = (gf - pred).abs();
                if jump_m > config.gf_threshold_m {
                    return Some(ResetReason::GeometryFree { jump_m });
                }
            }
        }
        if let Some(mw) = mw_m {
            if self.mw_n >= 1 {
                let sigma = if self.mw_n >= 2 {
                    (self.mw_m2 / f64::from(self.mw_n - 1)).sqrt()
                } else {
                    0.0
                };
                let jump_m = (mw - self.mw_mean).abs();
                if jump_m > config.mw_k_sigma * sigma.max(config.mw_sigma_floor_m) {
                    return Some(ResetReason::MelbourneWubbena { jump_m });
                }
            }
        }
        None
    }

    /// Adds the epoch's values to the arc.
    #[inline(always)]
    pub(crate) fn push(&mut self, t_ns: i64, gf_m: Option<f64>, mw_m: Option<f64>) {
        if let Some(gf) = gf_m {
            self.gf[0] = self.gf[1];
            self.gf[1] = (t_ns, gf);
            self.gf_count = (self.gf_count + 1).min(2);
        }
        if let Some(mw) = mw_m {
            self.mw_n += 1;
            let d = mw - self.mw_mean;
            self.mw_mean += d / f64::from(self.mw_n);
            self.mw_m2 += d * (mw - self.mw_mean);
        }
    }
}
