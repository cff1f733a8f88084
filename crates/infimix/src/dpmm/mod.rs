//! Dirichlet-process mixtures of Gaussians with a Normal-inverse-Wishart base
//! measure: collapsed Gibbs sampling with split-merge moves, the concentration
//! update of Escobar and West, and truncated variational inference.

pub(crate) mod categorical;
pub mod concentration;
pub mod gibbs;
pub mod mixture;
pub mod vi;
