//! softpid — from a soft robotic finger to a tuned, verified discrete PID controller.
//!
//! Data flows one way (see `docs/architecture.md` §2):
//!
//! ```text
//! plant ── experiment ──> Dataset ──> ident ──> Model ──> control ──> Controller
//! ```
//!
//! * [`plant`] — the pseudo-rigid-body soft finger (reduced-coordinate dynamics, dry friction,
//!   ΔR output in cm), behind the [`plant::Plant`] trait.
//! * [`experiment`] — PRBS designs, the experiment runner and [`experiment::Dataset`] I/O.
//! * [`ident`] — ARX / ARMAX estimation and order selection, producing [`ident::Model`].
//! * [`poly`] — real polynomials and the one root finder (Schur–Cohn, root reflection), below
//!   both [`ident`] and [`control`] and importing nothing else of softpid.
//! * [`control`] — discrete transfer functions, PID, root locus and tuning.
//! * [`report`] — HTML/Markdown reports with SVG figures and the controller as C.
//! * [`session`] — the user's whole work in one file: atomic save, validated load, migration.
//! * `gui` (feature `gui`) — the egui desktop window on the same [`app`] core as [`tui`].
//! * [`external`] — plant processes over the plant protocol (PyBullet/SoMo, a real finger):
//!   the one module besides the front ends that starts processes.
//! * [`fsio`] — the one atomic file write (temporary file, fsync, rename) every writer uses.
//! * [`sim`] — closed-loop simulation on the finger or a model: references, metrics, hunting
//!   and step checks, candidate selection, robustness sweeps.
//!
//! The core modules are pure and deterministic: no I/O besides explicit file helpers, no UI
//! types, no global state; every random draw takes an explicit seed.
//!
//! Conventions used throughout: sample time `ts` in seconds, input `u` in the finger's
//! actuation units (SoMo's `action1`), output `y` = ΔR in cm; polynomials in q⁻¹.

pub mod app;
pub mod cli;
pub mod control;
pub mod experiment;
pub mod external;
pub mod fsio;
#[cfg(feature = "gui")]
pub mod gui;
pub mod ident;
pub mod plant;
pub mod poly;
pub mod report;
pub mod session;
pub mod sim;
pub mod tui;
