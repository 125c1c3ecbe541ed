//! The four services over the shared `Service`, one file each: benchmarks and items,
//! submissions (client streaming), leaderboards, and rewards for RL trainers; with the status
//! mapping and the message conversions they share.

mod convert;
mod items;
mod leaderboards;
mod rewards;
mod status;
mod submissions;

pub use items::Benchmarks;
pub use leaderboards::Leaderboards;
pub use rewards::Rewards;
pub use status::status;
pub use submissions::Submissions;
