//! The plant's bus shell: decodes the controller's command of tick k−1, steps the core, and
//! publishes the truth of tick k. The only file of this crate that knows the bus.
//!
//! Roster inputs (in this order): `[0]` controller/command (ControlOutput, delayed edge).
//! Output: `truth` (PlantTruth) every tick.

use floe_bus::{Inputs, Output, Participant, StepError};
use floe_schemas::{Collision, ControlOutput, PlantTruth, TruthSubstep};

use crate::{
    ActuatorCommand, IceField, InitialState, Plant, PlantConfig, PlantError, PlantOutputs,
};

/// The plant as a lockstep participant.
pub struct PlantShell {
    plant: Plant,
    /// The command applied when no command has arrived yet (tick 1 reads tick 0's, so this is
    /// only used if the controller sends none): the initial actuator state.
    hold: ActuatorCommand,
}

impl PlantShell {
    pub fn new(
        cfg: &PlantConfig,
        ice: IceField,
        initial: InitialState,
    ) -> Result<Self, PlantError> {
        let hold = ActuatorCommand {
            shaft_rev_s: initial.actuators.shaft_rev_s,
            delta_s_rad: initial.actuators.delta_s_rad,
            delta_r_rad: initial.actuators.delta_r_rad,
        };
        Ok(PlantShell {
            plant: Plant::new(cfg, ice, initial)?,
            hold,
        })
    }

    /// Steps the core with a command (used in-process and by open-loop manoeuvres).
    pub fn step_command(
        &mut self,
        tick: u64,
        cmd: &ActuatorCommand,
    ) -> Result<PlantTruth, PlantError> {
        let out = self.plant.step(tick, cmd)?;
        Ok(truth_sample(&out))
    }

    /// The core (read-only), e.g. for the ice field.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }
}

/// Maps the core's outputs to the bus sample.
pub fn truth_sample(o: &PlantOutputs) -> PlantTruth {
    PlantTruth {
        t_s: o.t_s,
        eta: o.eta,
        nu: o.nu,
        nu_dot: o.nu_dot,
        actuators: [
            o.actuators.shaft_rev_s,
            o.actuators.delta_s_rad,
            o.actuators.delta_r_rad,
        ],
        ice_draft_m: o.ice_draft_m,
        snow_m: o.freeboard_m.unwrap_or(0.0),
        altitude_m: o.altitude_m,
        draft_ahead_m: o.draft_ahead_m,
        current_ned_mps: o.current_ned_mps,
        ice_drift_ned_mps: [o.ice_drift_ne_mps[0], o.ice_drift_ne_mps[1], 0.0],
        energy_tick_j: o.propulsion_energy_tick_j,
        energy_total_j: o.propulsion_energy_total_j,
        collisions: o
            .collisions
            .iter()
            .map(|c| Collision {
                t_s: c.t_s,
                position_ned_m: c.contact_point_ned_m,
                speed_mps: c.speed_mps,
                impact_angle_rad: c.impact_angle_rad,
                draft_m: c.draft_m,
            })
            .collect(),
        substeps: o
            .substeps
            .iter()
            .map(|s| TruthSubstep {
                t_s: s.t_s,
                eta: s.eta,
                nu: s.nu,
                nu_dot: s.nu_dot,
            })
            .collect(),
    }
}

impl Participant for PlantShell {
    fn step(
        &mut self,
        tick: u64,
        _sim_time_ns: u64,
        inputs: &Inputs<'_>,
    ) -> Result<Vec<Output>, StepError> {
        let cmd = match inputs.get::<ControlOutput>(0)? {
            Some(c) => ActuatorCommand {
                shaft_rev_s: c.command[0],
                delta_s_rad: c.command[1],
                delta_r_rad: c.command[2],
            },
            None => self.hold,
        };
        let truth = self
            .step_command(tick, &cmd)
            .map_err(|e| StepError::Core(e.to_string()))?;
        Ok(vec![Output::of("truth", &truth, 0)?])
    }
}
