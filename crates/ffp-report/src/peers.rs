//! Section 5: the outside peers' results, read from the JSON `scripts/peers/run_peers.py` writes.

use std::path::Path;

use serde::Deserialize;

use crate::table::{Table, ms, ratio, sci};
use crate::{ReportError, Result};

/// One peer at one size.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
pub struct PeerRow {
    /// The tool and its mode, e.g. `RTK Joseph forward projector`.
    pub peer: String,
    /// What it computes: `sum` or `mip`.
    pub kind: String,
    /// N of the N^3 volume.
    pub size: usize,
    /// Image `[M1, M2]`.
    #[serde(default)]
    pub image: Option<[usize; 2]>,
    /// Threads it ran on.
    #[serde(default)]
    pub threads: Option<usize>,
    /// Median seconds per view (setup excluded).
    #[serde(default)]
    pub s_per_view: Option<f64>,
    /// The ffp image it is compared with: `ffp` (`--method ffp`) or `sum`/`mip` (our ray caster).
    #[serde(default)]
    pub compared_with: String,
    /// Relative L2 difference against that ffp image (the alignment check).
    #[serde(default)]
    pub rel_l2_vs_ours: Option<f64>,
    /// Relative L2 difference against `ffp --tol 5e-7` (the exact discrete answer), for sums.
    #[serde(default)]
    pub rel_l2_vs_exact: Option<f64>,
    /// Our `ffp --tol 1e-3` seconds per view for this image, measured by the same script run.
    #[serde(default)]
    pub ffp_s_per_view: Option<f64>,
    /// `s_per_view / ffp_s_per_view`.
    #[serde(default)]
    pub ratio: Option<f64>,
    /// For RTK's sum: the `--tol` of the same-accuracy comparison (RTK's error rounded down).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matched_tol: Option<f64>,
    /// Our seconds per view at `matched_tol`, same run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matched_ffp_s_per_view: Option<f64>,
    /// The error our image at `matched_tol` reached against the exact answer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matched_ffp_rel_l2_vs_exact: Option<f64>,
    /// `s_per_view / matched_ffp_s_per_view`: the peer's time over ours at no worse accuracy.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matched_ratio: Option<f64>,
    /// Anything to know.
    #[serde(default)]
    pub note: Option<String>,
}

/// The JSON file of a peers run.
#[derive(Debug, Clone, Deserialize, serde::Serialize)]
pub struct PeersFile {
    /// When it ran.
    #[serde(default)]
    pub date: String,
    /// Where it ran.
    #[serde(default)]
    pub machine: String,
    /// Phantom used.
    #[serde(default)]
    pub phantom: String,
    /// View, degrees.
    #[serde(default)]
    pub view_deg: [f64; 3],
    /// Versions of the peers.
    #[serde(default)]
    pub versions: std::collections::BTreeMap<String, String>,
    /// Rows.
    pub peers: Vec<PeerRow>,
    /// Notes (peers skipped and why).
    #[serde(default)]
    pub notes: Vec<String>,
}

/// Reads a peers file.
///
/// # Errors
/// [`ReportError::Io`] if unreadable, [`ReportError::Peers`] if it is not a peers file.
pub fn read(path: &Path) -> Result<PeersFile> {
    let text = crate::read_text(path)?;
    serde_json::from_str(&text).map_err(|e| ReportError::Peers {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// The peers table. `own_ffp_ms(n)` gives this report run's `ffp --tol 1e-3` time for the `N x N`
/// image of `N^3`, for a second ratio measured across runs.
#[must_use]
pub fn table(file: &PeersFile, own_ffp_ms: &dyn Fn(usize) -> Option<f64>) -> String {
    let mut t = Table::new(&[
        "peer",
        "kind",
        ">N",
        ">s per view",
        ">ffp s per view (same run)",
        ">peer / ffp",
        ">peer / ffp (this report's ffp)",
        "compared with",
        ">rel. L2 vs ours",
        ">rel. L2 vs exact",
        "note",
    ]);
    for r in &file.peers {
        let own = own_ffp_ms(r.size).map(|x| x / 1e3);
        t.row(vec![
            r.peer.clone(),
            r.kind.clone(),
            r.size.to_string(),
            r.s_per_view.map_or("-".into(), ms),
            r.ffp_s_per_view.map_or("-".into(), ms),
            r.ratio.map_or("-".into(), ratio),
            match (r.s_per_view, own) {
                (Some(s), Some(o)) if o > 0.0 => ratio(s / o),
                _ => "-".into(),
            },
            r.compared_with.clone(),
            r.rel_l2_vs_ours.map_or("-".into(), sci),
            r.rel_l2_vs_exact.map_or("-".into(), sci),
            r.note.clone().unwrap_or_default(),
        ]);
    }
    t.to_markdown()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_minimal_file_and_tabulates() {
        let f: PeersFile = serde_json::from_str(
            r#"{"peers": [{"peer": "RTK", "kind": "sum", "size": 64, "s_per_view": 0.002,
                "ffp_s_per_view": 0.0001, "ratio": 20.0, "compared_with": "sum",
                "rel_l2_vs_ours": 1e-6}]}"#,
        )
        .unwrap();
        let md = table(&f, &|n| (n == 64).then_some(0.2));
        assert!(
            md.contains(
                "| RTK | sum | 64 | 2.00e-3 | 1.00e-4 | 20.0x | 10.0x | sum | 1.0e-6 | - |  |"
            ),
            "{md}"
        );
    }
}
