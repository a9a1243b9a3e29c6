//! How much of the machine's CPU time went to other guests of its hypervisor while a benchmark
//! ran (Linux's `steal` ticks): on a shared virtual machine that is what makes one run's times
//! 1.5–2x another's, so a report says it beside its figures.

/// The machine's aggregate CPU ticks (the `cpu` line of `/proc/stat`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CpuTicks {
    /// All ticks: user, nice, system, idle, iowait, irq, softirq and steal.
    pub total: u64,
    /// Ticks the hypervisor gave to other guests while this one wanted to run.
    pub steal: u64,
}

/// The aggregate `cpu` line of a `/proc/stat` text; `None` if it has none or it is malformed.
pub fn parse_cpu_ticks(stat: &str) -> Option<CpuTicks> {
    let line = stat.lines().find(|l| l.split_whitespace().next() == Some("cpu"))?;
    let ticks: Vec<u64> = line.split_whitespace().skip(1).map(|t| t.parse().ok()).collect::<Option<_>>()?;
    // The guest columns after steal are already counted in user and nice.
    let first8 = ticks.get(..8)?;
    Some(CpuTicks { total: first8.iter().sum(), steal: first8[7] })
}

/// The machine's CPU ticks now, where the system reports them (`/proc/stat`: Linux).
pub fn cpu_ticks() -> Option<CpuTicks> {
    std::fs::read_to_string("/proc/stat").ok().as_deref().and_then(parse_cpu_ticks)
}

/// The share of the CPU time between two readings that other guests took; `None` without two
/// readings or with no time between them.
pub fn steal_share(before: Option<CpuTicks>, after: Option<CpuTicks>) -> Option<f64> {
    let (before, after) = (before?, after?);
    let total = after.total.checked_sub(before.total)?;
    let steal = after.steal.checked_sub(before.steal)?;
    (total > 0).then(|| steal as f64 / total as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `/proc/stat` text as Linux writes it: the aggregate line first, then one per CPU.
    const STAT: &str = "cpu  1582576 17 105720 790265 1786 0 684 18193 0 0\n\
                        cpu0 791288 8 52860 395132 893 0 342 9096 0 0\n\
                        intr 123 0 0\n";

    #[test]
    fn the_aggregate_line_gives_all_ticks_and_the_stolen_ones() {
        let t = parse_cpu_ticks(STAT).expect("a cpu line");
        assert_eq!(t, CpuTicks { total: 1582576 + 17 + 105720 + 790265 + 1786 + 684 + 18193, steal: 18193 });
    }

    #[test]
    fn a_stat_text_without_a_whole_cpu_line_gives_nothing() {
        assert_eq!(parse_cpu_ticks("cpu0 1 2 3 4 5 6 7 8\n"), None, "a per-CPU line only");
        assert_eq!(parse_cpu_ticks("cpu 1 2 3 4 5 6 7\n"), None, "no steal column");
        assert_eq!(parse_cpu_ticks("cpu 1 2 x 4 5 6 7 8\n"), None, "a tick that is not a number");
    }

    #[test]
    fn the_steal_share_is_the_stolen_part_of_the_ticks_between_two_readings() {
        let at = |total, steal| Some(CpuTicks { total, steal });
        assert_eq!(steal_share(at(1000, 10), at(1400, 110)), Some(0.25));
        assert_eq!(steal_share(at(1000, 10), at(1000, 10)), None, "no time between them");
        assert_eq!(steal_share(None, at(1400, 110)), None);
        assert_eq!(steal_share(at(1400, 110), at(1000, 10)), None, "readings out of order");
    }
}
