//! What differs between a native process and a browser tab (wasm32), in one place: the tab has
//! no threads to spread host work over, and cannot block on the GPU (its error scopes and
//! map-async callbacks resolve only once control returns to the page's event loop).

/// Whether the host can wait for the GPU (a read-back, a measurement); not in a page.
pub(crate) const CAN_WAIT: bool = cfg!(not(target_arch = "wasm32"));

/// Runs `a` and `b`, on two threads where there are threads; `a`'s panic comes back as its
/// `Err` (as [`std::thread::ScopedJoinHandle::join`] gives it).
#[cfg(not(target_arch = "wasm32"))]
pub(crate) fn join<A: Send, B>(
    a: impl FnOnce() -> A + Send,
    b: impl FnOnce() -> B,
) -> (std::thread::Result<A>, B) {
    std::thread::scope(|s| {
        let a = s.spawn(a);
        let b = b();
        (a.join(), b)
    })
}

/// Runs `a` and `b`, on two threads where there are threads; `a`'s panic comes back as its
/// `Err` (as [`std::thread::ScopedJoinHandle::join`] gives it).
#[cfg(target_arch = "wasm32")]
pub(crate) fn join<A, B>(
    a: impl FnOnce() -> A,
    b: impl FnOnce() -> B,
) -> (std::thread::Result<A>, B) {
    (Ok(a()), b())
}

/// Calls `f(index, chunk)` on each `chunk`-long piece of `data`, two pieces at a time on two
/// threads where there are threads.
pub(crate) fn for_each_chunk<T: Send>(
    data: &mut [T],
    chunk: usize,
    f: impl Fn(usize, &mut [T]) + Sync,
) {
    #[cfg(not(target_arch = "wasm32"))]
    std::thread::scope(|s| {
        for (i, piece) in data.chunks_mut(chunk).enumerate() {
            let f = &f;
            s.spawn(move || f(i, piece));
        }
    });
    #[cfg(target_arch = "wasm32")]
    for (i, piece) in data.chunks_mut(chunk).enumerate() {
        f(i, piece);
    }
}

/// Runs `f` in an error scope of `filter` and returns the error it caught. In the browser no
/// scope is pushed (waiting for one would never end): errors reach the device's
/// uncaptured-error handler, which the page shows.
pub(crate) fn scoped<T>(
    device: &wgpu::Device,
    filter: wgpu::ErrorFilter,
    f: impl FnOnce() -> T,
) -> (T, Option<wgpu::Error>) {
    #[cfg(not(target_arch = "wasm32"))]
    {
        let scope = device.push_error_scope(filter);
        let out = f();
        (out, pollster::block_on(scope.pop()))
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = (device, filter);
        (f(), None)
    }
}
