//! talus
