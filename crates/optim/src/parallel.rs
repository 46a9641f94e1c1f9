//! Optional data parallelism (rayon behind the `parallel` feature). Every helper processes each
//! item independently, so results do not depend on the number of threads. The serial path
//! walks the items as they come, without collecting them: an iteration of the solver then
//! allocates nothing.

/// Minimum items per rayon task: below this, splitting costs more than it saves.
const MIN_ITEMS_PER_TASK: usize = 64;

/// `f` run on every item, on rayon's pool when `parallel`; the first error in item order.
/// The serial path stops at that error, the parallel one runs every item.
pub(crate) fn try_for_each<T: Send, E: Send>(
    mut items: impl Iterator<Item = T>,
    parallel: bool,
    f: impl Fn(T) -> Result<(), E> + Sync + Send,
) -> Result<(), E> {
    #[cfg(feature = "parallel")]
    if parallel {
        use rayon::prelude::*;
        let items: Vec<T> = items.collect();
        let results: Vec<Result<(), E>> = items
            .into_par_iter()
            .with_min_len(MIN_ITEMS_PER_TASK)
            .map(f)
            .collect();
        return results.into_iter().collect();
    }
    let _ = (parallel, MIN_ITEMS_PER_TASK);
    items.try_for_each(f)
}

/// `f` run on every item, on rayon's pool when `parallel`.
pub(crate) fn for_each<T: Send>(
    items: impl Iterator<Item = T>,
    parallel: bool,
    f: impl Fn(T) + Sync + Send,
) {
    let infallible = try_for_each(items, parallel, |item| {
        f(item);
        Ok::<(), std::convert::Infallible>(())
    });
    let Ok(()) = infallible;
}
