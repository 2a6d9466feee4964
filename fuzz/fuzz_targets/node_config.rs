//! The node's YAML configuration on hostile text: parsed and validated
//! (every crate's checks included, endpoints and TLS settings too) without
//! a panic; an accepted file gives the filter its timing and settings and
//! the session its TLS entries and access list.
#![no_main]

use lbcbf_node::NodeConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cfg) = serde_saphyr::from_str::<NodeConfig>(text)
        && cfg.validate().is_ok()
    {
        let _ = cfg.timing();
        let _ = cfg.filter_settings();
        let _ = cfg.margin_settings();
        // the Zenoh settings the session would get: TLS entries, the
        // access list
        let _ = lbcbf_node::security::tls_entries(&cfg);
        let _ = lbcbf_node::security::acl(&cfg);
    }
});
