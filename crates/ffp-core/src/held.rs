//! [`Held`]: data a renderer borrows for a scope or shares for as long as it lives.

use std::ops::Deref;
use std::sync::Arc;

/// A `T` that is either borrowed for `'a` or shared through an [`Arc`], so one renderer type
/// serves both a caller that keeps the data on its stack (`RayCaster::new(&volume)`) and one that
/// must own everything it holds (a background worker, a Python object): `Held<'static, T>`.
#[derive(Debug)]
pub enum Held<'a, T> {
    /// Borrowed for `'a`.
    Borrowed(&'a T),
    /// Shared ownership.
    Shared(Arc<T>),
}

impl<T> Clone for Held<'_, T> {
    fn clone(&self) -> Self {
        match self {
            Self::Borrowed(t) => Self::Borrowed(t),
            Self::Shared(t) => Self::Shared(Arc::clone(t)),
        }
    }
}

impl<T> Deref for Held<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        match self {
            Self::Borrowed(t) => t,
            Self::Shared(t) => t,
        }
    }
}

impl<'a, T> From<&'a T> for Held<'a, T> {
    fn from(t: &'a T) -> Self {
        Self::Borrowed(t)
    }
}

impl<T> From<Arc<T>> for Held<'static, T> {
    fn from(t: Arc<T>) -> Self {
        Self::Shared(t)
    }
}

impl<T> Held<'_, T> {
    /// Whether `self` and `other` hold the very same `T` (not an equal one).
    #[must_use]
    pub fn same(&self, other: &Self) -> bool {
        std::ptr::eq::<T>(&**self, &**other)
    }
}
