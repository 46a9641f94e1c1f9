//! Optimisation variables: manifolds with a retraction, stored type-erased in [`Values`].

use crate::lie::{LieGroup, Se2, Se3, Sim3, So3};
use nalgebra::SVector;
use std::any::Any;
use std::fmt::Debug;
use std::marker::PhantomData;

mod tilt;
pub use tilt::TiltRotation;

/// A variable on a manifold of dimension [`DIM`](Variable::DIM). Implement it for your own types
/// to optimise them; the built-in groups use the right perturbation `X ⊕ δ = X · Exp(δ)`.
pub trait Variable: Clone + Debug + Send + Sync + 'static {
    /// Dimension of the tangent space.
    const DIM: usize;
    /// `self ⊕ δ`, with `delta.len() == DIM`.
    fn retract(&self, delta: &[f64]) -> Self;
    /// The `δ` with `self ⊕ δ = other`, written into `out` (`out.len() == DIM`).
    fn local(&self, other: &Self, out: &mut [f64]);
    /// Whether every number in the value is finite.
    fn is_finite(&self) -> bool;
}

macro_rules! lie_variable {
    ($t:ty, $n:literal, $finite:expr) => {
        impl Variable for $t {
            const DIM: usize = $n;
            fn retract(&self, delta: &[f64]) -> Self {
                self.plus(&SVector::<f64, $n>::from_column_slice(delta))
            }
            fn local(&self, other: &Self, out: &mut [f64]) {
                out.copy_from_slice(self.minus(other).as_slice());
            }
            fn is_finite(&self) -> bool {
                let f: fn(&$t) -> bool = $finite;
                f(self)
            }
        }
    };
}

fn finite(values: impl IntoIterator<Item = f64>) -> bool {
    values.into_iter().all(f64::is_finite)
}

/// Whether a rotation and translation are finite.
fn rigid_finite(rotation: &So3, translation: &nalgebra::Vector3<f64>) -> bool {
    finite(
        rotation
            .quaternion()
            .coords
            .iter()
            .chain(translation.iter())
            .copied(),
    )
}

lie_variable!(So3, 3, |r| finite(r.quaternion().coords.iter().copied()));
lie_variable!(Se3, 6, |x| rigid_finite(&x.rotation, &x.translation));
lie_variable!(Sim3, 7, |x| rigid_finite(&x.rotation, &x.translation)
    && x.scale.is_finite()
    && x.scale > 0.0);
lie_variable!(Se2, 3, |x| finite(
    [x.rotation.re, x.rotation.im]
        .into_iter()
        .chain(x.translation.iter().copied())
));

impl<const N: usize> Variable for SVector<f64, N> {
    const DIM: usize = N;
    fn retract(&self, delta: &[f64]) -> Self {
        self + SVector::<f64, N>::from_column_slice(delta)
    }
    fn local(&self, other: &Self, out: &mut [f64]) {
        out.copy_from_slice((other - self).as_slice());
    }
    fn is_finite(&self) -> bool {
        finite(self.iter().copied())
    }
}

/// Index of a variable in its [`Values`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VariableId(pub usize);

/// A typed handle to a variable; copyable, and convertible to its [`VariableId`].
#[derive(Debug, PartialEq, Eq, Hash)]
pub struct Key<V> {
    id: VariableId,
    _type: PhantomData<fn() -> V>,
}

impl<V> Clone for Key<V> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<V> Copy for Key<V> {}

impl<V> Key<V> {
    /// The untyped id.
    pub fn id(self) -> VariableId {
        self.id
    }
}

impl<V> From<Key<V>> for VariableId {
    fn from(key: Key<V>) -> Self {
        key.id
    }
}

/// Object-safe view of a [`Variable`], so values of different types live in one container.
pub trait DynVariable: Debug + Send + Sync {
    /// Tangent dimension.
    fn dim(&self) -> usize;
    /// For downcasting to the concrete type.
    fn as_any(&self) -> &dyn Any;
    /// `self ⊕ δ` as a new boxed value.
    fn retract_boxed(&self, delta: &[f64]) -> Box<dyn DynVariable>;
    /// Writes `base ⊕ δ` into `self`; `base` must have the same type.
    fn assign_retracted(&mut self, base: &dyn DynVariable, delta: &[f64]);
    /// A boxed copy.
    fn clone_boxed(&self) -> Box<dyn DynVariable>;
    /// Whether every number in the value is finite.
    fn is_finite(&self) -> bool;
    /// Name of the concrete type, for error messages.
    fn type_name(&self) -> &'static str;
}

impl<V: Variable> DynVariable for V {
    fn dim(&self) -> usize {
        V::DIM
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn retract_boxed(&self, delta: &[f64]) -> Box<dyn DynVariable> {
        Box::new(self.retract(delta))
    }
    fn assign_retracted(&mut self, base: &dyn DynVariable, delta: &[f64]) {
        if let Some(base) = base.as_any().downcast_ref::<V>() {
            *self = base.retract(delta);
        }
    }
    fn clone_boxed(&self) -> Box<dyn DynVariable> {
        Box::new(self.clone())
    }
    fn is_finite(&self) -> bool {
        Variable::is_finite(self)
    }
    fn type_name(&self) -> &'static str {
        std::any::type_name::<V>()
    }
}

/// The values of all variables of a problem, addressed by [`Key`] or [`VariableId`].
#[derive(Debug, Default)]
pub struct Values {
    slots: Vec<Box<dyn DynVariable>>,
}

impl Clone for Values {
    fn clone(&self) -> Self {
        Self {
            slots: self.slots.iter().map(|v| v.clone_boxed()).collect(),
        }
    }
}

impl Values {
    /// An empty set of values.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a variable and returns its key.
    pub fn insert<V: Variable>(&mut self, value: V) -> Key<V> {
        self.slots.push(Box::new(value));
        Key {
            id: VariableId(self.slots.len() - 1),
            _type: PhantomData,
        }
    }

    /// The typed key of an existing variable, if `id` holds a `V`.
    pub fn key<V: Variable>(&self, id: VariableId) -> Option<Key<V>> {
        self.get_dyn(id)?.as_any().downcast_ref::<V>()?;
        Some(Key {
            id,
            _type: PhantomData,
        })
    }

    /// The value of a variable (`None` if the key belongs to another problem).
    pub fn get<V: Variable>(&self, key: Key<V>) -> Option<&V> {
        self.get_dyn(key.id)?.as_any().downcast_ref()
    }

    /// Replaces the value of a variable; returns false if the key is not of this problem.
    pub fn set<V: Variable>(&mut self, key: Key<V>, value: V) -> bool {
        match self.slots.get_mut(key.id.0) {
            Some(slot) if slot.as_any().is::<V>() => {
                *slot = Box::new(value);
                true
            }
            _ => false,
        }
    }

    /// The type-erased value of a variable.
    pub fn get_dyn(&self, id: VariableId) -> Option<&dyn DynVariable> {
        self.slots.get(id.0).map(|b| &**b)
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there are no variables.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Iterates over the type-erased values in id order.
    pub fn iter(&self) -> impl Iterator<Item = (VariableId, &dyn DynVariable)> {
        self.slots
            .iter()
            .enumerate()
            .map(|(i, v)| (VariableId(i), &**v))
    }

    /// Writes `base ⊕ δ` into `self` for the variables listed with their offsets into `delta`.
    pub(crate) fn assign_retracted(
        &mut self,
        base: &Values,
        offsets: &[Option<usize>],
        delta: &[f64],
    ) {
        for ((slot, base), offset) in self.slots.iter_mut().zip(&base.slots).zip(offsets) {
            if let Some(o) = *offset {
                slot.assign_retracted(&**base, &delta[o..o + base.dim()]);
            }
        }
    }
}
