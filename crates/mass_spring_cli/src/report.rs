//! `mass-spring report`: what a scene does not need, measured over a run through the plugin
//! ([`ModelReport`]) — motion that stays in a plane or on a line, conditional links never
//! active, rupture links far from their limits, macro-links that never acted, masses that never
//! moved, negligible links — each with the saving it would bring, named as the file names them.

use bevy_mass_spring_physics::{ModelReport, PhysicsVector};
use mass_spring_scene::SceneFile;
use serde_json::{Value, json};

use crate::{refused, start};

/// Runs `file` for `seconds` with a report, and gives the report as JSON: `steps`, `seconds`,
/// `masses`, `links`, `findings` (`kind`, `detail`, `saving`, `masses` by name, `links` by
/// their index in the file's order, `macro_link`, `dimension`).
pub(crate) fn report_scene<V: PhysicsVector>(
    file: &SceneFile,
    name: &str,
    seconds: f64,
    threads: usize,
) -> Result<Value, String> {
    let mut scene = start::<V>(file, name, threads)?;
    refused(&mut scene, name)?;
    scene
        .world_mut()
        .insert_resource(ModelReport::<V>::default());
    let steps = (seconds * f64::from(file.sample_rate)).round().max(1.0);
    let steps =
        u32::try_from(steps as u64).map_err(|_| format!("--seconds {seconds}: too long"))?;
    let ran = scene.run(steps);
    let world = scene.world();
    let solver = world.resource::<bevy_mass_spring_physics::MassSpringSolver<V>>();
    let report = world.resource::<ModelReport<V>>();
    let spawned = scene.spawned();
    let findings: Vec<Value> = report
        .findings(solver)
        .iter()
        .map(|f| {
            let masses: Vec<&str> = (f.masses.iter())
                .filter_map(|e| spawned.masses.iter().position(|m| m == e))
                .map(|i| spawned.names[i].as_str())
                .collect();
            let links: Vec<usize> = (f.links.iter())
                .filter_map(|e| spawned.links.iter().position(|l| l == e))
                .collect();
            json!({
                "kind": f.kind.name(),
                "detail": f.detail,
                "saving": f.saving,
                "masses": masses,
                "links": links,
                "macro_link": f.macro_link,
                "dimension": f.dimension,
            })
        })
        .collect();
    Ok(json!({
        "steps": ran,
        "seconds": ran as f64 / f64::from(file.sample_rate),
        "masses": spawned.masses.len(),
        "links": spawned.links.len(),
        "diverged": ran < u64::from(steps),
        "findings": findings,
    }))
}

/// The report for a reader: one paragraph a finding, a few names each.
pub(crate) fn to_text(name: &str, report: &Value) -> String {
    use std::fmt::Write as _;
    let mut out = format!(
        "{name}: {} masses, {} links, over {} s ({} steps)\n",
        report["masses"], report["links"], report["seconds"], report["steps"]
    );
    if report["diverged"] == true {
        out.push_str("the run diverged before the end: the report covers the steps before\n");
    }
    let findings = report["findings"]
        .as_array()
        .map_or(&[][..], |f| f.as_slice());
    if findings.is_empty() {
        out.push_str("every part of the model acted: nothing to leave out\n");
    }
    for f in findings {
        let _ = write!(out, "- {}", f["detail"].as_str().unwrap_or(""));
        let saving = f["saving"].as_f64().unwrap_or(0.0);
        if saving > 0.0 {
            let _ = write!(out, " (≈ {:.0} % of that work)", 100.0 * saving);
        }
        let names: Vec<String> = (f["masses"].as_array().into_iter().flatten())
            .map(|m| m.as_str().unwrap_or("").to_string())
            .chain((f["links"].as_array().into_iter().flatten()).map(|l| format!("link #{l}")))
            .collect();
        if !names.is_empty() {
            let shown = names.iter().take(8).cloned().collect::<Vec<_>>().join(", ");
            let more = names.len().saturating_sub(8);
            let _ = write!(out, ": {shown}");
            if more > 0 {
                let _ = write!(out, " and {more} more");
            }
        }
        out.push('\n');
    }
    out
}
