//! Background housekeeping: recover jobs whose server died, delete old finished
//! jobs, follow library changes, and check a database that could not be written.

use std::sync::Arc;
use std::time::Duration;

use super::Jobs;

/// Every `interval`: requeue (or fail) running jobs whose lease expired, delete
/// finished jobs older than `ttl`, reload the library when its version in the
/// database moved, and probe storage marked unavailable. Ends at shutdown.
pub fn spawn(jobs: Arc<Jobs>, ttl: Duration, interval: Duration) -> tokio::task::JoinHandle<()> {
    let mut shutdown = jobs.subscribe_shutdown();
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(interval);
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        loop {
            tokio::select! {
                _ = tick.tick() => {}
                _ = shutdown.changed() => break,
            }
            if !jobs.storage.probe(&jobs.pool).await {
                continue;
            }
            if let Err(err) = jobs.recover().await {
                jobs.storage.failed(&err);
                tracing::warn!(%err, "recovering jobs failed");
            }
            match super::db::prune(&jobs.pool, ttl.as_secs()).await {
                Ok(0) => {}
                Ok(n) => tracing::info!(pruned = n, "pruned old jobs"),
                Err(err) => {
                    jobs.storage.failed(&err);
                    tracing::warn!(%err, "pruning jobs failed");
                }
            }
            if let Err(err) = jobs.library.reload_if_changed(&jobs.pool).await {
                tracing::warn!(%err, "reloading the motion library failed");
            }
        }
    })
}
