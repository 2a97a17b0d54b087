//! The IR's expressions: the [`Expr`] node, the hash-consing [`ExprArena`] that gives equal
//! sub-expressions one [`ExprId`], and [`Value`] (a scalar, vector or matrix of expressions of
//! one physical dimension).

use std::collections::HashMap;

use super::{DelayId, ExprId, ParamId, TfId};
use crate::units::Dim;

/// A node of an expression tree. Values are SI; trees are hash-consed in [`ExprArena`], so equal
/// sub-expressions share one [`ExprId`].
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Expr {
    /// An SI number, stored as `f64::to_bits`.
    Literal(u64),
    /// A parameter leaf (fixed, uncertain, angle or tunable).
    Param(ParamId),
    Neg(ExprId),
    Add(ExprId, ExprId),
    Sub(ExprId, ExprId),
    Mul(ExprId, ExprId),
    Div(ExprId, ExprId),
    /// Integer power.
    Powi(ExprId, i32),
    /// Real power `a^b` (dimensionless `a` and `b`).
    Pow(ExprId, ExprId),
    Sqrt(ExprId),
    Sin(ExprId),
    Cos(ExprId),
    Tan(ExprId),
    /// The Laplace variable `s` (transfer functions only).
    Laplace,
    /// The transfer function of a `tf` (transfer functions only).
    Tf(TfId),
    /// The Padé approximation of a `delay` (transfer functions only).
    Delay(DelayId),
    /// Block-diagonal matrix of transfer functions (transfer functions only).
    Diag(Vec<ExprId>),
    /// Identity matrix of size n (transfer functions only).
    Eye(u32),
    /// A matrix of scalar transfer functions (gains), row-major (transfer functions only).
    Matrix {
        rows: u32,
        cols: u32,
        elems: Vec<ExprId>,
    },
}

/// Hash-consing arena of [`Expr`].
#[derive(Clone, Debug, Default)]
pub struct ExprArena {
    nodes: Vec<Expr>,
    lookup: HashMap<Expr, ExprId>,
}

impl ExprArena {
    pub fn add(&mut self, e: Expr) -> ExprId {
        if let Some(&id) = self.lookup.get(&e) {
            return id;
        }
        let id = ExprId(self.nodes.len() as u32);
        self.nodes.push(e.clone());
        self.lookup.insert(e, id);
        id
    }
    pub fn literal(&mut self, v: f64) -> ExprId {
        // -0.0 and 0.0 are one node
        self.add(Expr::Literal(if v == 0.0 {
            0.0f64.to_bits()
        } else {
            v.to_bits()
        }))
    }
    pub fn get(&self, id: ExprId) -> &Expr {
        &self.nodes[id.index()]
    }
    pub fn len(&self) -> usize {
        self.nodes.len()
    }
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
    /// The literal value of a node, if it is a literal.
    pub fn as_literal(&self, id: ExprId) -> Option<f64> {
        match self.get(id) {
            Expr::Literal(b) => Some(f64::from_bits(*b)),
            _ => None,
        }
    }
}

/// A scalar, vector or matrix of expressions of one dimension; `elems` is row-major, `rows × cols`.
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    pub dim: Dim,
    pub rows: usize,
    pub cols: usize,
    pub elems: Vec<ExprId>,
}

impl Value {
    pub fn scalar(dim: Dim, e: ExprId) -> Self {
        Value {
            dim,
            rows: 1,
            cols: 1,
            elems: vec![e],
        }
    }
    pub fn is_scalar(&self) -> bool {
        self.rows == 1 && self.cols == 1
    }
    /// A 1×n or n×1 value has n elements.
    pub fn is_vector(&self, n: usize) -> bool {
        (self.rows == 1 || self.cols == 1) && self.elems.len() == n
    }
}
