//! Service tests: a real server on 127.0.0.1:0 with a temporary SQLite database, over HTTP.

mod backends;
mod calibrations;
mod cli;
mod closed_sets;
mod comparisons;
mod contract;
mod deletion;
mod disk_full;
mod durability;
mod events;
mod fan_out;
mod hardening;
mod helpers;
mod http;
mod jobs;
mod migrations;
mod openapi;
mod optimizations;
mod postgres;
mod queue;
mod store_faults;
mod sweeps;
mod tmpfs;
mod tokens;
mod validation;
mod worker_faults;
