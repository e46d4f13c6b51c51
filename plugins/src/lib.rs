//! # talus-plugins
//!
//! The plugins that ship with talus: yield criteria ([`yield_criteria`]), body layouts
//! ([`layouts`]), contact sub-models ([`contact`]), fields ([`fields`]), spin protocols ([`protocols`]) and body
//! shapes ([`shapes`]). Each plugin is one file holding its struct, its `typetag` registration and its
//! [`talus_core::registry::PluginDescriptor`].
//!
//! A binary or test must *link* this crate for the registrations to exist; naming it once
//! (`use talus_plugins as _;`) is enough.
#![warn(missing_docs)]

pub mod contact;
pub mod fields;
pub mod layouts;
pub mod protocols;
pub mod shapes;
pub mod yield_criteria;
