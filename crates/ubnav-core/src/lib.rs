//! ubnav-core: UAV navigation under uncertainty.
//!
//! The crate is organised like the system it implements (Vanegas & Gonzalez 2016, Figure 1):
//! a generic generative POMDP interface ([`pomdp`]), particle beliefs ([`belief`]), the models
//! that implement the interface ([`models`]: the UAV navigation and target-finding problem), and
//! the declarative scenario files those models are built from ([`scenario`]). The layers and
//! what depends on what: docs/architecture.md.

pub mod belief;
pub mod changes;
pub mod control;
pub mod error;
pub mod evaluation;
pub mod frames;
pub mod geometry;
pub mod identify;
pub mod models;
pub mod observation;
pub mod pomdp;
pub mod rng;
pub mod runtime;
pub mod scenario;
pub mod seconds;
pub mod vehicle;
pub mod solvers;

pub use error::{ModelError, ScenarioError};

/// The worked examples of docs/architecture.md (adding a model, adding a solver) run as tests.
#[doc = include_str!("../../../docs/architecture.md")]
#[cfg(doctest)]
pub struct ArchitectureDoc;
pub use pomdp::{ActionId, Pomdp, Step};
pub use rng::Rng;
