//! The layers a report reads: those with a realization table at the tree's root, each with the parameters
//! its per-run layer files record in their metadata (`tapas layer` writes them), so a layer of any name —
//! `tapas layer --name custom` included — is known by what it is, not by what it is called.

use std::path::{Path, PathBuf};

use crate::analysis::layer::LayerParams;
use crate::error::{Error, Result};
use crate::io::parquet::read_metadata;
use crate::io::schema::{self, metadata};

/// A layer of the campaign: its name and its parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// The name in the file names (`layer_NAME.parquet`, `realizations_NAME.parquet`).
    pub name: String,
    /// Its parameters, from the layer files' metadata.
    pub params: LayerParams,
}

/// The names of the layers with a realization table at the root of `tree`, sorted.
pub fn layers_with_tables(tree: &Path) -> Result<Vec<String>> {
    let prefix = schema::realizations_file("");
    let (head, tail) = prefix
        .split_once(".parquet")
        .map_or((prefix.as_str(), ""), |(h, _)| (h, ".parquet"));
    let mut out = Vec::new();
    for e in std::fs::read_dir(tree).map_err(|e| Error::io(tree, e))? {
        let name = e.map_err(|e| Error::io(tree, e))?.file_name();
        let name = name.to_string_lossy();
        if let Some(layer) = name.strip_prefix(head).and_then(|n| n.strip_suffix(tail)) {
            out.push(layer.to_string());
        }
    }
    out.sort();
    Ok(out)
}

/// The parameters of layer `name` as its layer files in `runs` record them. Every run that holds the
/// layer must record the same; at least one must hold it. Errors name the file.
pub fn layer_params(runs: &[PathBuf], name: &str) -> Result<LayerParams> {
    let file = schema::layer_file(name);
    let mut found: Option<(PathBuf, LayerParams)> = None;
    for run in runs {
        let path = run.join(&file);
        if !path.is_file() {
            continue;
        }
        let text = read_metadata(&path)?
            .into_iter()
            .find(|(k, _)| k == metadata::STAGE_PARAMS)
            .map(|(_, v)| v);
        let params = text
            .as_deref()
            .and_then(LayerParams::from_metadata)
            .ok_or_else(|| Error::Format {
                path: path.clone(),
                what: format!(
                    "metadata `{}` missing or not `depth=… thickness=… wall_margin=…` (rerun `tapas layer`)",
                    metadata::STAGE_PARAMS
                ),
            })?;
        match &found {
            None => found = Some((path, params)),
            Some((first, p)) if *p != params => {
                return Err(Error::Format {
                    path,
                    what: format!(
                        "layer `{name}` is {} here but {} in {}: one name, two definitions",
                        params.to_metadata(),
                        p.to_metadata(),
                        first.display()
                    ),
                });
            }
            Some(_) => {}
        }
    }
    found.map(|(_, p)| p).ok_or_else(|| Error::Format {
        path: runs.first().map_or_else(PathBuf::new, |r| r.join(&file)),
        what: format!("no run holds `{file}`: the layer's parameters are unknown (run `tapas layer`)"),
    })
}

/// The layers `names` (those with a realization table, [`layers_with_tables`]), each with its
/// parameters read from `runs`.
pub fn campaign_layers(names: &[String], runs: &[PathBuf]) -> Result<Vec<Layer>> {
    names
        .iter()
        .map(|name| {
            let params = layer_params(runs, name)?;
            Ok(Layer {
                name: name.clone(),
                params,
            })
        })
        .collect()
}

/// The layers of F7's thickness sweep: those centred where `fluct` is (depth + thickness/2), with the
/// margins and flatness of `means`; sorted by thickness.
pub fn thickness_sweep<'a>(layers: &'a [Layer], means: &LayerParams, fluct: &LayerParams) -> Vec<&'a Layer> {
    let centre = fluct.depth + 0.5 * fluct.thickness;
    let mut out: Vec<&Layer> = layers
        .iter()
        .filter(|l| {
            let p = &l.params;
            (p.depth + 0.5 * p.thickness - centre).abs() < 1e-9
                && (p.wall_margin, p.base_margin, p.flat)
                    == (means.wall_margin, means.base_margin, means.flat)
        })
        .collect();
    out.sort_by(|a, b| a.params.thickness.total_cmp(&b.params.thickness));
    out
}

/// The flat twin of `means` (F8): the layer with its parameters but depth below the mean surface.
pub fn flat_twin<'a>(layers: &'a [Layer], means: &LayerParams) -> Option<&'a Layer> {
    let twin = LayerParams { flat: true, ..*means };
    layers.iter().find(|l| l.params == twin)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(name: &str) -> Layer {
        Layer {
            name: format!("custom_{name}"),
            params: LayerParams::from_name(name).unwrap(),
        }
    }

    #[test]
    fn the_sweep_and_the_flat_twin_are_found_by_parameters_not_names() {
        let layers: Vec<Layer> = [
            "D10_T3_M2_B2",
            "D10_T15_M2_B2",
            "D17_T1_M2_B2",
            "D16_T3_M2_B2",
            "D15_T5_M2_B2",
            "D13_T9_M2_B2",
            // Centred at 17.5 but another margin, and flat: not in the sweep.
            "D16_T3_M3_B2",
            "D16_T3_M2_B2_flat",
            "D10_T3_M2_B2_flat",
            "D10_T3_M2_flat",
        ]
        .iter()
        .map(|n| layer(n))
        .collect();
        let means = LayerParams::from_name("D10_T3_M2_B2").unwrap();
        let fluct = LayerParams::from_name("D10_T15_M2_B2").unwrap();
        let sweep: Vec<f64> = thickness_sweep(&layers, &means, &fluct)
            .iter()
            .map(|l| l.params.thickness)
            .collect();
        assert_eq!(sweep, [1.0, 3.0, 5.0, 9.0, 15.0]);
        assert_eq!(
            flat_twin(&layers, &means).unwrap().name,
            "custom_D10_T3_M2_B2_flat"
        );
        let plain = LayerParams::from_name("D10_T3_M2").unwrap();
        assert_eq!(flat_twin(&layers, &plain).unwrap().name, "custom_D10_T3_M2_flat");
        assert!(flat_twin(&layers, &fluct).is_none());
    }

    /// A layer file in `run` named `name` whose metadata records `params` (no rows: only the footer is read).
    fn layer_file(run: &Path, name: &str, params: &str) {
        std::fs::create_dir_all(run).unwrap();
        let meta = [(metadata::STAGE_PARAMS.to_string(), params.to_string())];
        crate::io::parquet::write_table(
            &run.join(schema::layer_file(name)),
            schema::layer_schema(),
            &meta,
            &[],
        )
        .unwrap();
    }

    #[test]
    fn a_custom_layer_name_is_read_from_the_files_metadata_and_must_be_one_definition() {
        let dir = std::env::temp_dir().join(format!("tapas-layers-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let runs: Vec<PathBuf> = (0..3).map(|r| dir.join(format!("r{r}"))).collect();
        layer_file(
            &runs[0],
            "custom",
            "depth=12 thickness=4 wall_margin=2 base_margin=1.5",
        );
        layer_file(
            &runs[2],
            "custom",
            "depth=12 thickness=4 wall_margin=2 base_margin=1.5",
        );
        // A run without the layer is passed over; the parameters are those recorded.
        let p = layer_params(&runs, "custom").unwrap();
        assert_eq!(
            (p.depth, p.thickness, p.wall_margin, p.base_margin, p.flat),
            (12.0, 4.0, 2.0, 1.5, false)
        );
        // The same name defined twice: an error naming both files.
        layer_file(&runs[1], "custom", "depth=12 thickness=5 wall_margin=2");
        let e = layer_params(&runs, "custom").unwrap_err().to_string();
        assert!(
            e.contains("r1") && e.contains("r0") && e.contains("two definitions"),
            "{e}"
        );
        // No run holds it, or its metadata is not a layer's.
        assert!(
            layer_params(&runs, "other")
                .unwrap_err()
                .to_string()
                .contains("no run holds")
        );
        layer_file(&runs[0], "broken", "depth=12");
        let e = layer_params(&runs, "broken").unwrap_err().to_string();
        assert!(e.contains("tapas.stage_params") && e.contains("r0"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
