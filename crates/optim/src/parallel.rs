//! Optional data parallelism (rayon behind the `parallel` feature). Every helper processes each
//! item independently, so results do not depend on the number of threads.

/// Minimum items per rayon task: below this, splitting costs more than it saves.
const MIN_ITEMS_PER_TASK: usize = 64;

/// `f` applied to every item, on rayon's pool when `parallel`.
pub(crate) fn map<T: Send, R: Send>(
    items: &mut [T],
    parallel: bool,
    f: impl Fn(&mut T) -> R + Sync + Send,
) -> Vec<R> {
    #[cfg(feature = "parallel")]
    if parallel {
        use rayon::prelude::*;
        return items
            .par_iter_mut()
            .with_min_len(MIN_ITEMS_PER_TASK)
            .map(f)
            .collect();
    }
    let _ = (parallel, MIN_ITEMS_PER_TASK);
    items.iter_mut().map(f).collect()
}

/// `f` run on every item, on rayon's pool when `parallel`.
pub(crate) fn for_each<T: Send>(items: &mut [T], parallel: bool, f: impl Fn(&mut T) + Sync + Send) {
    map(items, parallel, f);
}
