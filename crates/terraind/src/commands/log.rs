//! `terraind log …`: MCAP log tools. The logic is in `terrain_log`.

use anyhow::{Context, Result};
use terrain_log::{RecoverOptions, recover as recover_file};

use crate::cli::RecoverArgs;

/// `terraind log recover IN OUT [--force]`: writes OUT and prints what it kept.
pub fn recover(a: &RecoverArgs) -> Result<()> {
    let report = recover_file(&a.input, &a.output, &RecoverOptions { force: a.force })
        .with_context(|| format!("recovering {}", a.input.display()))?;
    let topics: Vec<String> = report
        .messages_by_topic
        .iter()
        .map(|(topic, n)| format!("{topic} {n}"))
        .collect();
    println!(
        "{}: {} messages from {} complete chunks ({}), {} channels, {} schemas, {} metadata, {} attachments",
        a.output.display(),
        report.messages,
        report.chunks,
        if topics.is_empty() {
            "none".to_string()
        } else {
            topics.join(", ")
        },
        report.channels,
        report.schemas,
        report.metadata,
        report.attachments,
    );
    if report.bad_chunks > 0 {
        eprintln!(
            "terraind: warning: {} chunks of {} did not decode and were left out",
            report.bad_chunks,
            a.input.display()
        );
    }
    match &report.stopped {
        Some(why) => eprintln!(
            "terraind: {} was unfinished; read up to its last complete record ({why})",
            a.input.display()
        ),
        None => eprintln!(
            "terraind: {} was already a finished file",
            a.input.display()
        ),
    }
    Ok(())
}
