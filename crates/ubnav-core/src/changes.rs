//! Changes of a model's environment while a policy is in use (Kurniawati & Yadav 2013,
//! Section 5): the interface a model implements so that a solver can follow them.
//!
//! A model that can change implements [`ChangeableModel`]: it applies a change to itself and
//! says, as boxes in the space of its *spatial keys* (the part of a state a change is local in,
//! e.g. the UAV's position), which stored states the change may affect and how
//! ([`ChangeFlags`]); an optional exact test ([`ChangeableModel::refine`]) refines each
//! candidate. ABT revises the histories the change reaches (`solvers::abt`); POMCP drops the
//! particles it deletes and rebuilds its search.

use rstar::{AABB, Envelope};

use crate::error::ModelError;
use crate::pomdp::{ActionId, Pomdp};
use crate::rng::Rng;

/// What a change does to a stored state (a bit set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ChangeFlags(pub u8);

impl ChangeFlags {
    pub const NONE: ChangeFlags = ChangeFlags(0);
    /// The reward of steps from the state changed.
    pub const REWARD: ChangeFlags = ChangeFlags(1);
    /// The transition from the state changed (for some action).
    pub const TRANSITION: ChangeFlags = ChangeFlags(2);
    /// The observation received on reaching the state changed.
    pub const OBSERVATION: ChangeFlags = ChangeFlags(4);
    /// The state is no longer possible.
    pub const DELETED: ChangeFlags = ChangeFlags(8);

    pub fn contains(self, other: ChangeFlags) -> bool {
        self.0 & other.0 == other.0 && other.0 != 0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }
}

impl std::ops::BitOr for ChangeFlags {
    type Output = ChangeFlags;
    fn bitor(self, rhs: ChangeFlags) -> ChangeFlags {
        ChangeFlags(self.0 | rhs.0)
    }
}

impl std::ops::BitOrAssign for ChangeFlags {
    fn bitor_assign(&mut self, rhs: ChangeFlags) {
        self.0 |= rhs.0;
    }
}

/// A closed box of spatial keys and what the change does to the states whose key lies in it.
#[derive(Debug, Clone, PartialEq)]
pub struct AffectedRegion<K> {
    pub min: K,
    pub max: K,
    pub flags: ChangeFlags,
}

/// What a change affects.
#[derive(Debug, Clone, PartialEq)]
pub struct ChangeImpact<K> {
    pub regions: Vec<AffectedRegion<K>>,
    /// The change alters the belief over the hidden state: every root particle goes through
    /// [`ChangeableModel::remap_state`] and every sequence through the root is revised.
    pub remap: bool,
}

impl<K> Default for ChangeImpact<K> {
    fn default() -> Self {
        Self { regions: Vec::new(), remap: false }
    }
}

/// A model whose environment can change during a mission, for ABT's policy revision.
///
/// Regions may be conservative: a state flagged but not really affected is simulated again,
/// which costs time but no accuracy. States outside every region must be unaffected.
pub trait ChangeableModel: Pomdp {
    /// A change of the environment.
    type Change: Clone + std::fmt::Debug;
    /// The spatial part of a state: a point of an `rstar` point type with at least two
    /// dimensions, e.g. `[f64; 3]` (pad a one-dimensional key with a constant).
    type SpatialKey: rstar::Point<Scalar = f64> + Copy + Send + Sync + 'static;

    fn spatial_key(&self, state: &Self::State) -> Self::SpatialKey;

    /// The edges of the cells of the spatial index, per key dimension (an edge that is not
    /// positive and finite leaves its dimension undivided); about the size of a change's regions
    /// is a good choice. `None` (the default): one cell, so that a change scans every entry.
    fn index_cell(&self) -> Option<Self::SpatialKey> {
        None
    }

    /// Applies `change` to the model and says which stored states it affects. On an error the
    /// model is unchanged.
    fn apply_change(&mut self, change: &Self::Change) -> Result<ChangeImpact<Self::SpatialKey>, ModelError>;

    /// The exact effect on `state`, whose key lies in `region` (called after the change).
    /// Default: the region's flags.
    fn refine(&self, region: &AffectedRegion<Self::SpatialKey>, _state: &Self::State) -> ChangeFlags {
        region.flags
    }

    /// Whether a stored step `state --action--> next` (with `observation` and `reward`) that the
    /// change flagged with `flags` is still what the changed model produces with the same random
    /// draws: `Some(true)` spares its revision, `Some(false)` or `None` (cannot tell, the
    /// default) has it simulated again. (TAPIR's models replay a step from stored transition
    /// parameters; a generative model can say so here when it can recover its draws.)
    fn step_unchanged(&self, _state: &Self::State, _action: ActionId, _next: &Self::State, _observation: &Self::Observation, _reward: f64, _flags: ChangeFlags) -> Option<bool> {
        None
    }

    /// For a change with [`ChangeImpact::remap`]: the state redrawn under the changed model, or
    /// `None` when it has no counterpart. Default: the state as it is.
    fn remap_state(&self, state: &Self::State, _rng: &mut Rng) -> Result<Option<Self::State>, ModelError> {
        Ok(Some(state.clone()))
    }
}

/// Shared models change by copy-on-write ([`std::sync::Arc::make_mut`]): the solver's copy
/// changes, other holders keep theirs.
impl<M: ChangeableModel + Clone> ChangeableModel for std::sync::Arc<M> {
    type Change = M::Change;
    type SpatialKey = M::SpatialKey;
    fn spatial_key(&self, state: &Self::State) -> Self::SpatialKey {
        (**self).spatial_key(state)
    }
    fn index_cell(&self) -> Option<Self::SpatialKey> {
        (**self).index_cell()
    }
    fn apply_change(&mut self, change: &Self::Change) -> Result<ChangeImpact<Self::SpatialKey>, ModelError> {
        std::sync::Arc::make_mut(self).apply_change(change)
    }
    fn refine(&self, region: &AffectedRegion<Self::SpatialKey>, state: &Self::State) -> ChangeFlags {
        (**self).refine(region, state)
    }
    fn remap_state(&self, state: &Self::State, rng: &mut Rng) -> Result<Option<Self::State>, ModelError> {
        (**self).remap_state(state, rng)
    }
    fn step_unchanged(&self, state: &Self::State, action: ActionId, next: &Self::State, observation: &Self::Observation, reward: f64, flags: ChangeFlags) -> Option<bool> {
        (**self).step_unchanged(state, action, next, observation, reward, flags)
    }
}

/// What the change described by `impact` does to `state`: the refined flags of every region
/// holding its key (the model is the changed one).
pub fn flags_of<M: ChangeableModel>(model: &M, impact: &ChangeImpact<M::SpatialKey>, state: &M::State) -> ChangeFlags {
    let key = model.spatial_key(state);
    let mut flags = ChangeFlags::NONE;
    for region in &impact.regions {
        if AABB::from_corners(region.min, region.max).contains_point(&key) {
            flags |= model.refine(region, state);
        }
    }
    flags
}

/// The root particles after a change described by `impact` (the model is the changed one):
/// those it makes impossible dropped, the others passed through
/// [`ChangeableModel::remap_state`] when the change redraws the hidden state; with the numbers
/// removed and remapped. Both solvers' `apply_change` start from it.
pub fn changed_particles<M: ChangeableModel>(model: &M, impact: &ChangeImpact<M::SpatialKey>, particles: &[M::State], rng: &mut Rng) -> Result<(Vec<M::State>, usize, usize), ModelError> {
    let mut kept = Vec::with_capacity(particles.len());
    let (mut removed, mut remapped) = (0, 0);
    for s in particles {
        if flags_of(model, impact, s).contains(ChangeFlags::DELETED) {
            removed += 1;
        } else if !impact.remap {
            kept.push(s.clone());
        } else if let Some(s) = model.remap_state(s, rng)? {
            remapped += 1;
            kept.push(s);
        } else {
            removed += 1;
        }
    }
    Ok((kept, removed, remapped))
}

