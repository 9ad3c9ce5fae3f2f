//! The quick settle is defined once (`SettlePreset::quick()`: criterion and ballistic flight): the campaign
//! files that claim to use it must say exactly that, so a change to one is caught in the others.

use tapas::run::campaign::CampaignConfig;
use tapas::run::preset::SettlePreset;

fn campaign(file: &str) -> CampaignConfig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("pipelines")
        .join(file);
    let text = std::fs::read_to_string(&path).unwrap();
    CampaignConfig::from_toml(&text, &path.display().to_string()).unwrap()
}

#[test]
fn paper_and_findings_campaigns_use_the_defined_settle() {
    for file in ["paper.toml", "findings.toml"] {
        let c = campaign(file);
        let quick = SettlePreset::quick();
        assert_eq!(c.run.static_criterion, quick.criterion, "{file}");
        assert!(quick.is_used_by(&c.run), "{file}");
        assert_eq!(SettlePreset::of(&c.run), Some(quick), "{file}");
        // The paper's integration step: the predicted-velocity opt-in is not on.
        assert_eq!(c.run.model.dt, 1e-4, "{file}");
        assert!(!c.run.model.predicted_velocity, "{file}");
    }
}
