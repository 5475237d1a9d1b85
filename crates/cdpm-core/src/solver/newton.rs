//! The switch from Gauss–Newton to Newton steps within one fusion solve, and its
//! safeguard (see the loop in `Robot::solve_from` and [`SolverOptions::newton`]).
//!
//! [`SolverOptions::newton`]: crate::SolverOptions::newton

use nalgebra::{RealField, SMatrix, convert};

/// Newton steps are taken from poses whose predicted cost is at most this many times the
/// number of measurements (the noise level: the cost of the true pose is about one per
/// measurement). Farther out the residuals come mostly from the pose error rather than the
/// noise and Gauss–Newton's step is the better one; the second derivatives would only cost
/// time.
const NEWTON_COST: f64 = 4.0;

/// Newton steps only where a step is predicted to lower the cost by at most
/// `1/NEWTON_DROP` of it: the residuals are then mostly noise, which is what slows
/// Gauss–Newton.
const NEWTON_DROP: f64 = 4.0;

/// Newton steps start once two successive Gauss–Newton steps contract by less than this:
/// a faster contraction reaches the tolerance in about as few evaluations as Newton's
/// (each of which costs about a third more).
const NEWTON_THETA: f64 = 0.03;

/// Successive failed Newton steps (contracting no better than the Gauss–Newton steps
/// before them, or raising the cost) after which a run goes back to Gauss–Newton. One is
/// too few: the first Newton step from a pose where Gauss–Newton was slow may still be
/// outside Newton's quadratic region.
const NEWTON_STRIKES: u32 = 2;

/// Gauss–Newton contracting by more than this ratio per step where Newton steps start
/// cannot reach the tolerance within the iteration limit: Newton steps then stay on however
/// they fare (angles-only CoGiRo solves at the noise level, where the pose is fixed to
/// about 10 cm, contract by about this much).
const NEWTON_CRAWL: f64 = 0.5;

/// A Newton step within this many step tolerances of convergence is not judged by its
/// contraction: there the steps are rounding-sized and their ratios erratic (angles-only
/// CoGiRo solves at the noise level lost their Newton steps to such ratios and ran into
/// the iteration limit).
const NEWTON_ROUNDING: f64 = 1e3;

/// When a run takes Newton steps. Newton terms come once Gauss–Newton has shown a slow
/// contraction, and only where the residuals left are noise: the step removes little of the
/// cost (were the cost mostly the pose's error, Gauss–Newton would converge fast on its own)
/// and what remains is at the noise level.
///
/// The safeguard: Newton steps must contract at least as well as the Gauss–Newton steps
/// that called for them (`gn_theta`, their ratio at the switch, or by half) and must lower
/// the cost undamped; a rejected one is retried as an undamped Gauss–Newton step.
/// [`NEWTON_STRIKES`] successive failures turn Newton steps off for the rest of the run, so
/// the switch costs at most a couple of iterations over plain Gauss–Newton
/// (`tests/newton_stall.rs`).
pub(super) struct Newton<T> {
    /// Whether this run may take Newton steps at all.
    allowed: bool,
    /// Whether Gauss–Newton has been slow, so that Newton steps are wanted.
    mode: bool,
    off: bool,
    gn_theta: T,
    /// Whether Gauss–Newton contracted so slowly at the switch that it could not finish
    /// on its own: then failed Newton steps are only retried, never turned off.
    gn_crawls: bool,
    rearmed: bool,
    strikes: u32,
    /// Whether the last accepted step was an undamped Newton step.
    last: bool,
    /// The noise-level cost below which Newton steps are taken ([`NEWTON_COST`]).
    near: T,
}

impl<T: RealField + Copy> Newton<T> {
    /// For a sample of `used` measurements; `allowed`: the options ask for Newton steps and
    /// the robot has their second derivatives.
    #[inline]
    pub(super) fn new(used: usize, allowed: bool) -> Self {
        Newton {
            allowed,
            mode: false,
            off: false,
            gn_theta: T::one(),
            gn_crawls: false,
            rearmed: false,
            strikes: 0,
            last: false,
            near: convert::<f64, T>(NEWTON_COST * used as f64),
        }
    }

    /// Takes in the norm of the step just computed (`tolerance`: the step tolerance;
    /// `last_step`: the previous accepted undamped step's norm): judges the last Newton
    /// step by it, and switches Newton steps on where Gauss–Newton is slow.
    #[inline]
    pub(super) fn after_step(&mut self, step: T, tolerance: T, last_step: Option<T>) {
        let crawl = convert::<f64, T>(NEWTON_CRAWL);
        if self.last {
            // Steps near the tolerance contract erratically (rounding): only a slow step
            // well above it is a failure.
            let slow = step > convert::<f64, T>(NEWTON_ROUNDING) * tolerance
                && last_step.is_some_and(|prev| step > self.gn_theta * prev);
            self.strikes = if slow { self.strikes + 1 } else { 0 };
            self.strike_out();
        }
        // Gauss–Newton crawling after Newton steps were turned off: they get one more
        // chance (the pose may have left the region where they failed).
        if self.off && !self.rearmed && last_step.is_some_and(|prev| step > crawl * prev) {
            (self.off, self.rearmed, self.strikes) = (false, true, 0);
        }
        let theta = convert::<f64, T>(NEWTON_THETA);
        if !self.mode
            && !self.off
            && self.allowed
            && let Some(prev) = last_step.filter(|&prev| step > theta * prev)
        {
            self.mode = true;
            self.gn_theta = (step / prev).max(convert(0.5));
            self.gn_crawls = step > crawl * prev;
        }
    }

    /// Whether the candidate pose is evaluated with second derivatives, for a step that is
    /// predicted to lower the cost `cost` by `drop`.
    #[inline]
    pub(super) fn second_order(&self, drop: T, cost: T) -> bool {
        self.mode && drop * convert::<f64, T>(NEWTON_DROP) <= cost && cost - drop <= self.near
    }

    /// A step was accepted; `newton`: it was an undamped Newton step.
    #[inline]
    pub(super) fn accepted(&mut self, newton: bool) {
        self.last = newton;
    }

    /// An undamped Newton step raised the cost.
    #[inline]
    pub(super) fn failed(&mut self) {
        self.strikes += 1;
        self.strike_out();
    }

    #[inline]
    fn strike_out(&mut self) {
        self.off |= self.strikes >= NEWTON_STRIKES && !self.gn_crawls;
        self.mode &= !self.off;
    }
}

/// The Newton matrices of the current pose and of the candidate, made (zeroed) only once a
/// Newton step is taken, which most solves never do: `store[current]` is the current
/// pose's (when `valid`), the other one the candidate's.
pub(super) struct Hessians<T, const N: usize> {
    store: Option<[SMatrix<T, N, N>; 2]>,
    current: usize,
    valid: bool,
}

impl<T: RealField + Copy, const N: usize> Hessians<T, N> {
    #[inline]
    pub(super) fn new() -> Self {
        Hessians {
            store: None,
            current: 0,
            valid: false,
        }
    }

    /// The current pose's Newton matrix, if it was evaluated with second derivatives.
    #[inline]
    pub(super) fn current(&self) -> Option<&SMatrix<T, N, N>> {
        self.store
            .as_ref()
            .filter(|_| self.valid)
            .map(|m| &m[self.current])
    }

    /// Where the candidate's Newton matrix is evaluated.
    #[inline]
    pub(super) fn candidate(&mut self) -> &mut SMatrix<T, N, N> {
        &mut self.store.get_or_insert([SMatrix::zeros(); 2])[1 - self.current]
    }

    /// The candidate became the current pose; `second`: it was evaluated with second
    /// derivatives.
    #[inline]
    pub(super) fn accept(&mut self, second: bool) {
        self.valid = second;
        if second {
            self.current = 1 - self.current;
        }
    }

    /// The next step from the current pose is a Gauss–Newton step.
    #[inline]
    pub(super) fn forget_current(&mut self) {
        self.valid = false;
    }
}
