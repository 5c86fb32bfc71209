//! The race track as Python sees it (`VecEnv.track`): resolved and validated by Rust, copied
//! once at construction into plain values, handed out as dicts.

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A race task's resolved track.
pub(crate) struct TrackInfo {
    /// Track name.
    name: String,
    /// Start position [m, world].
    start: [f64; 3],
    /// Arena box corners [m, world].
    arena_min: [f64; 3],
    arena_max: [f64; 3],
    /// Gates in passing order.
    gates: Vec<GateInfo>,
}

/// One gate of [`TrackInfo`].
struct GateInfo {
    /// Centre of the opening [m, world].
    centre: [f64; 3],
    /// Gate axes as world unit vectors: x (passing direction), y, z.
    axes: [[f64; 3]; 3],
    /// Opening half size along the gate's y and z [m].
    half: [f64; 2],
    /// Frame border width [m].
    frame: f64,
}

impl TrackInfo {
    /// The values of `track`.
    pub fn new(track: &slung_tasks::race::Track) -> Self {
        let spec = &track.spec;
        let gates = track
            .gates
            .iter()
            .map(|g| GateInfo {
                centre: g.centre.to_array(),
                axes: [0, 1, 2].map(|k| g.rotation.col(k).to_array()),
                half: g.half,
                frame: g.frame,
            })
            .collect();
        Self {
            name: spec.name.clone(),
            start: spec.start.position,
            arena_min: spec.arena.min,
            arena_max: spec.arena.max,
            gates,
        }
    }

    /// The dict of `VecEnv.track`: `name`, `start`, `arena_min`, `arena_max`, and `gates`, each
    /// a dict with `centre`, `axes`, `half_size` and `frame` (lists of floats, SI units).
    pub fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("name", &self.name)?;
        d.set_item("start", self.start.to_vec())?;
        d.set_item("arena_min", self.arena_min.to_vec())?;
        d.set_item("arena_max", self.arena_max.to_vec())?;
        let mut gates = Vec::with_capacity(self.gates.len());
        for gate in &self.gates {
            let g = PyDict::new(py);
            g.set_item("centre", gate.centre.to_vec())?;
            g.set_item(
                "axes",
                gate.axes.iter().map(|a| a.to_vec()).collect::<Vec<_>>(),
            )?;
            g.set_item("half_size", gate.half.to_vec())?;
            g.set_item("frame", gate.frame)?;
            gates.push(g);
        }
        d.set_item("gates", gates)?;
        Ok(d)
    }
}
