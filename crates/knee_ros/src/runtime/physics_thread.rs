//! The physics thread: owns the [`NodePhysics`]; advances it towards the node clock
//! as the [`Scheduler`] says, observes it at the publishing instants and sends the
//! observations to the publishing thread; applies run-time parameter changes between
//! increments, restarts after a divergence or a clock jump, applies the overrun policy
//! and writes `/diagnostics` once a second.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};

use knee_core::wear::WearMethod;
use knee_io::msgs::builtin_interfaces::Time;
use knee_io::outputs;
use knee_io::params::OverrunPolicy;
use knee_io::Params;

use super::diagnostics::{self, DivergenceStatus, Now, Period, DIVERGENCE_LATCH, LAG_WARN};
use super::inputs::Inputs;
use super::live_params::ParamChange;
use super::log::Logger;
use super::publish::Out;
use super::scheduler::{Plan, RunState, Scheduler};
use crate::clock::NodeClock;
use crate::input::InputCounters;
use crate::physics::NodePhysics;

/// What the physics thread shares with the rest of the node.
pub(crate) struct PhysicsShared {
    pub clock: Arc<NodeClock>,
    pub inputs: Arc<Inputs>,
    pub log: Arc<Logger>,
    pub out: mpsc::Sender<Out>,
    pub stop: Arc<AtomicBool>,
    pub params_rx: mpsc::Receiver<ParamChange>,
    pub node_fqn: String,
    pub state_topic: String,
}

/// What the physics thread did.
pub(crate) struct PhysicsResult {
    pub t: f64,
    pub simulated: f64,
    pub divergences: u64,
    pub overruns: u64,
    pub compute: f64,
    pub counters: knee_core::sim::Counters,
}

/// The overrun policy `coarsen`: a coarser mesh when the physics has been behind for
/// more than a second, at most every two seconds.
struct Coarsening {
    behind_since: Option<Instant>,
    hold_until: Instant,
    coarsest_said: bool,
    done: Vec<String>,
}

impl Coarsening {
    fn new() -> Coarsening {
        Coarsening {
            behind_since: None,
            hold_until: Instant::now(),
            coarsest_said: false,
            done: Vec::new(),
        }
    }

    /// Act on the physics' backlog [s] at simulation time `t`.
    fn check(
        &mut self,
        backlog: f64,
        t: f64,
        policy: OverrunPolicy,
        physics: &mut dyn NodePhysics,
        log: &Logger,
    ) {
        if backlog <= LAG_WARN {
            self.behind_since = None;
            return;
        }
        let since = *self.behind_since.get_or_insert_with(Instant::now);
        if policy != OverrunPolicy::Coarsen
            || since.elapsed() <= Duration::from_secs(1)
            || Instant::now() < self.hold_until
        {
            return;
        }
        if physics.coarsen() {
            let m = physics.mesh_size();
            log.warn(&format!(
                "physics {backlog:.3} s behind the clock: coarsened the contact mesh to {:.2} mm",
                m * 1e3
            ));
            self.done.push(format!("{:.2} mm at t = {t:.2} s", m * 1e3));
            self.hold_until = Instant::now() + Duration::from_secs(2);
            self.behind_since = None;
        } else if !self.coarsest_said {
            log.warn("physics behind the clock and the contact mesh is already the coarsest: falling behind");
            self.coarsest_said = true;
        }
    }
}

/// The physics thread's state between two passes of its loop.
struct PhysicsLoop {
    physics: Box<dyn NodePhysics>,
    sh: PhysicsShared,
    params: Params,
    sched: Scheduler,
    /// Simulation time reached [s].
    t: f64,
    /// Simulation time integrated, summed over restarts [s].
    simulated: f64,
    divergences: u64,
    last_divergence: Option<(Instant, String)>,
    /// The last divergence was in a published report (ERROR once, then WARN).
    divergence_reported: bool,
    overruns: u64,
    cycles_completed: u64,
    compute: Duration,
    coarsening: Coarsening,
    last_state: RunState,
    period: Period,
    flexion_moment: f64,
    started: bool,
}

/// The inputs as one pass of the loop reads them.
struct Reading {
    now: Option<f64>,
    known: Option<f64>,
    counters: InputCounters,
}

impl PhysicsLoop {
    fn new(physics: Box<dyn NodePhysics>, sh: PhysicsShared, params: Params) -> PhysicsLoop {
        let t = physics.time();
        let sched = Scheduler::new(
            t,
            params.publish_rate,
            params.pressure_rate,
            params.input_timeout,
        );
        let period = Period::new(t, sh.clock.t());
        PhysicsLoop {
            physics,
            sh,
            params,
            sched,
            t,
            simulated: 0.0,
            divergences: 0,
            last_divergence: None,
            divergence_reported: true,
            overruns: 0,
            cycles_completed: 0,
            compute: Duration::ZERO,
            coarsening: Coarsening::new(),
            last_state: RunState::WaitingForClock,
            period,
            flexion_moment: 0.0,
            started: false,
        }
    }

    /// Loop until the node stops.
    fn run(mut self) -> PhysicsResult {
        while !self.sh.stop.load(Ordering::SeqCst) {
            self.apply_changes();
            self.follow_clock_jump();
            let r = self.read_inputs();
            let plan = self.sched.plan(r.now, r.known);
            self.note_state(plan.state);
            let backlog = plan.target.map_or(0.0, |tg| (tg - self.t).max(0.0));
            self.period.note_backlog(backlog);
            self.coarsening.check(
                backlog,
                self.t,
                self.params.overrun_policy,
                self.physics.as_mut(),
                &self.sh.log,
            );
            if self.period.due() {
                self.report_diagnostics(&plan, &r);
            }
            self.start_when_inputs_come(r.known);
            match plan.target {
                Some(target) if target > self.t + 1e-9 => self.advance(target),
                caught_up => {
                    let wait = match caught_up {
                        None => Duration::from_millis(5),
                        Some(_) => self.sched.idle_wait(self.t, plan.input_limited),
                    };
                    self.wait_for_input(r.known, wait);
                }
            }
        }
        PhysicsResult {
            t: self.t,
            simulated: self.simulated,
            divergences: self.divergences,
            overruns: self.overruns,
            compute: self.compute.as_secs_f64(),
            counters: self.physics.counters(),
        }
    }

    /// Run-time parameter changes (validated by the parameter services), applied
    /// between increments.
    fn apply_changes(&mut self) {
        while let Ok(change) = self.sh.params_rx.try_recv() {
            apply_change(&change, self.physics.as_mut(), &self.sh.log, self.t);
            self.params = change.params;
            self.sched.set(
                self.t,
                self.params.publish_rate,
                self.params.pressure_rate,
                self.params.input_timeout,
            );
        }
    }

    /// A /clock that jumped back (a looping replay): clear the inputs, restart there.
    fn follow_clock_jump(&mut self) {
        if !self.sh.clock.take_jump() {
            return;
        }
        let t_new = self.sh.clock.t().unwrap_or(self.t);
        self.sh.inputs.lock().clear();
        self.restart(t_new);
        self.sh.log.warn(&format!(
            "/clock jumped back to t = {t_new:.3} s: inputs cleared, physics restarted"
        ));
    }

    fn restart(&mut self, t: f64) {
        self.physics.reset(t);
        self.t = self.physics.time();
        self.sched.regrid(self.t);
    }

    fn read_inputs(&self) -> Reading {
        let now = self.sh.clock.t();
        let b = self.sh.inputs.lock();
        Reading {
            now,
            known: b.known_until(),
            counters: b.counters(),
        }
    }

    /// Say when the inputs time out and when they come back.
    fn note_state(&mut self, state: RunState) {
        if state == self.last_state {
            return;
        }
        match state {
            RunState::Holding => self.sh.log.warn(&format!(
                "no input for more than input_timeout = {} s: holding the last input",
                self.params.input_timeout
            )),
            RunState::Running if self.last_state == RunState::Holding => {
                self.sh.log.info("inputs are back: following them again")
            }
            _ => {}
        }
        self.last_state = state;
    }

    fn report_diagnostics(&mut self, plan: &Plan, r: &Reading) {
        let divergence = match &self.last_divergence {
            Some(_) if !self.divergence_reported => DivergenceStatus::New,
            Some((at, _)) if at.elapsed() < DIVERGENCE_LATCH => {
                DivergenceStatus::Recovered(at.elapsed().as_secs_f64())
            }
            _ => DivergenceStatus::None,
        };
        self.divergence_reported = true;
        let now = Now {
            t: self.t,
            clock: self.sh.clock.t(),
            known: r.known,
            counters: self.physics.counters(),
            mesh_size: self.physics.mesh_size(),
            inputs: &r.counters,
            overruns: self.overruns,
            state: plan.state,
            divergences: self.divergences,
            last_divergence: self.last_divergence.as_ref().map(|d| d.1.as_str()),
            divergence,
            params: &self.params,
            coarsened: &self.coarsening.done,
            flexion_moment: self.flexion_moment,
            node_fqn: &self.sh.node_fqn,
            state_topic: &self.sh.state_topic,
        };
        let figures = self.period.close(&now);
        let statuses = diagnostics::statuses(&figures, &now);
        let clock = &self.sh.clock;
        let ns = clock.now_ns().unwrap_or_else(|| clock.stamp_ns(self.t));
        let _ = self.sh.out.send(Out::Diagnostics(
            outputs::diagnostic_array(Time::from_nanos(ns), statuses),
            ns,
        ));
    }

    /// Start the physics at the first instant both inputs are known instead of
    /// integrating the time before them.
    fn start_when_inputs_come(&mut self, known: Option<f64>) {
        let (false, Some(k)) = (self.started, known) else {
            return;
        };
        let first = self.sh.inputs.lock().first_known().unwrap_or(k);
        if first > self.t {
            self.restart(first);
            self.period.set_start(self.t);
        }
        self.started = true;
        self.sh.log.info(&format!(
            "first inputs received: simulation starts at t = {:.4} s",
            self.t
        ));
    }

    /// Sleep until an input comes or `wait` passes. The wait re-checks under the lock
    /// that no input came since `known` was read: a sample pushed (and notified) in
    /// between would otherwise sleep out the timeout.
    fn wait_for_input(&self, known: Option<f64>, wait: Duration) {
        let g = self.sh.inputs.lock();
        if g.known_until() == known {
            let _ = self.sh.inputs.cv.wait_timeout(g, wait);
        }
    }

    /// One increment towards `target`; what it makes due is sent to be published.
    fn advance(&mut self, target: f64) {
        let t_evt = self.sched.increment_end(self.t, target);
        let window = self.sh.inputs.lock().window(self.t);
        let w0 = Instant::now();
        let result = self.physics.advance_to(t_evt, &window);
        let spent = w0.elapsed();
        self.compute += spent;
        self.period.add_compute(spent);
        // An overrun: this increment took longer (wall time) than it simulated.
        if spent.as_secs_f64() > t_evt - self.t {
            self.overruns += 1;
        }
        if let Err(e) = result {
            self.diverged(&e, t_evt);
            return;
        }
        let t_before = self.t;
        self.t = self.physics.time().max(t_evt);
        self.simulated += self.t - t_before;
        let due = self.sched.due(self.t);
        if due.pose || due.contact {
            let obs = self.physics.observe(&window, due.contact);
            self.flexion_moment = obs.flexion_moment;
            let _ = self.sh.out.send(Out::State {
                obs: Box::new(obs),
                stamp: self.sh.clock.stamp_ns(self.t),
                pose: due.pose,
                contact: due.contact,
            });
        }
        self.publish_completed_cycle();
    }

    /// The physics left its domain: say so, restart at `t_evt`, report it now.
    fn diverged(&mut self, e: &knee_core::Error, t_evt: f64) {
        self.divergences += 1;
        let what = match e {
            knee_core::Error::Diverged { .. } => format!("{e}"),
            other => format!("physics error: {other}"),
        };
        self.sh.log.error(&format!(
            "{what}; resetting the physics to its initial state at t = {t_evt:.4} s (divergence {})",
            self.divergences
        ));
        self.last_divergence = Some((Instant::now(), what));
        self.divergence_reported = false;
        self.restart(t_evt);
        // Publish the event now rather than at the next diagnostics period.
        self.period.report_now();
    }

    fn publish_completed_cycle(&mut self) {
        let Some(w) = self.physics.completed_cycle() else {
            return;
        };
        let stamp = self.sh.clock.stamp_ns(self.t);
        self.cycles_completed += 1;
        let m = w.method(WearMethod::Iii);
        self.sh.log.info(&format!(
            "gait cycle {} completed at t = {:.3} s; damage estimated for {} cycles \
             (wear.cycles): max creep {:.3e} m, max linear wear {:.3e} m medial, {:.3e} m \
             lateral (method iii)",
            self.cycles_completed,
            self.t,
            w.cycles,
            w.max_creep,
            m.max_linear_medial,
            m.max_linear_lateral
        ));
        let _ = self.sh.out.send(Out::Wear(Box::new(w), stamp));
    }
}

/// The thread's loop, until `sh.stop` is set.
pub(crate) fn physics_thread(
    physics: Box<dyn NodePhysics>,
    sh: PhysicsShared,
    params: Params,
) -> PhysicsResult {
    PhysicsLoop::new(physics, sh, params).run()
}

/// Hand a validated change to the physics if it concerns it, and log the outcome.
fn apply_change(change: &ParamChange, physics: &mut dyn NodePhysics, log: &Logger, t: f64) {
    if change.is_friction() {
        if let Err(e) = physics.set_friction(&change.params.sim.friction) {
            log.error(&format!("physics refused {}: {e}", change.name));
            return;
        }
    }
    log.info(&format!(
        "parameter {} := {} applied at t = {t:.4} s",
        change.name, change.value
    ));
}
