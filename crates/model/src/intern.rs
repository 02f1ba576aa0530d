//! The `'static` names and tables a loaded model hands to the [`Activity`] trait, kept
//! once per distinct content.
//!
//! [`Activity`] hands out `&'static` parameter, result and plot tables because the
//! built-in activities are constants; a model read at run time has to make them. Doing
//! that with `Box::leak` per load would grow a server's memory with every model a student
//! runs. Here every string and every table is stored once per distinct *content* and
//! shared: running the same model again, or an edited model whose names did not change
//! (the usual edit: an equation, a number), stores nothing new. What grows is the
//! vocabulary of names, units and labels ever seen, a few bytes per new name, up to
//! [`CAPACITY`] bytes; beyond that, loading a model with new names fails with a clear
//! error instead of growing further (restarting the server empties the table).
//!
//! [`Activity`]: dynlab_activities::Activity

use std::any::{Any, TypeId};
use std::collections::{HashMap, HashSet};
use std::sync::{Mutex, OnceLock};

/// The most bytes of names and tables kept (about 64 MB).
pub const CAPACITY: usize = 64 << 20;

/// The table is full.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "this server has stored its limit of {} MB of model names and tables; models with new names can run again after it restarts",
    CAPACITY >> 20
)]
pub struct Full;

#[derive(Default)]
struct Store {
    strings: HashSet<&'static str>,
    /// Tables by (element type, Debug text of the content).
    tables: HashMap<(TypeId, String), &'static (dyn Any + Send + Sync)>,
    bytes: usize,
}

fn store() -> &'static Mutex<Store> {
    static STORE: OnceLock<Mutex<Store>> = OnceLock::new();
    STORE.get_or_init(|| Mutex::new(Store::default()))
}

/// `s`, stored once.
pub fn string(s: &str) -> Result<&'static str, Full> {
    let mut st = store().lock().unwrap_or_else(|e| e.into_inner());
    if let Some(&k) = st.strings.get(s) {
        return Ok(k);
    }
    if st.bytes + s.len() > CAPACITY {
        return Err(Full);
    }
    let k: &'static str = Box::leak(s.to_string().into_boxed_str());
    st.bytes += s.len();
    st.strings.insert(k);
    Ok(k)
}

/// `items` as a `'static` slice, stored once per distinct content (compared by its
/// `Debug` text, which for these plain tables of names and numbers is exact).
pub fn table<T>(items: Vec<T>) -> Result<&'static [T], Full>
where
    T: std::fmt::Debug + Send + Sync + 'static,
{
    if items.is_empty() {
        return Ok(&[]);
    }
    let key = (TypeId::of::<T>(), format!("{items:?}"));
    let mut st = store().lock().unwrap_or_else(|e| e.into_inner());
    if let Some(found) = st.tables.get(&key) {
        // Stored under T's TypeId, so the downcast succeeds.
        if let Some(v) = found.downcast_ref::<Box<[T]>>() {
            return Ok(v);
        }
    }
    let size = key.1.len() + std::mem::size_of_val(items.as_slice());
    if st.bytes + size > CAPACITY {
        return Err(Full);
    }
    // Stored as a `Box<[T]>` (sized, so it can be a `dyn Any`) behind a leaked box.
    #[allow(clippy::borrowed_box)]
    let boxed: &'static Box<[T]> = Box::leak(Box::new(items.into_boxed_slice()));
    st.bytes += size;
    st.tables.insert(key, boxed);
    Ok(boxed)
}

/// Bytes stored so far.
pub fn bytes() -> usize {
    store().lock().unwrap_or_else(|e| e.into_inner()).bytes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_content_is_stored_once() {
        let a = string("a-name-for-the-test").unwrap();
        let before = bytes();
        let b = string(&String::from("a-name-for-the-test")).unwrap();
        assert!(std::ptr::eq(a, b));
        let t1 = table(vec![(1.5_f64, "x")]).unwrap();
        let mid = bytes();
        let t2 = table(vec![(1.5_f64, "x")]).unwrap();
        assert!(std::ptr::eq(t1, t2));
        assert_eq!(bytes(), mid);
        assert!(mid > before);
        assert_ne!(table(vec![(2.5_f64, "x")]).unwrap(), t1);
    }
}
