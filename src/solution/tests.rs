use super::*;

/// A solution with every optional key present: `KEYS` is what it
/// serializes to, but the back-end's report section.
#[test]
fn keys_are_the_keys_a_solution_serializes_to() {
    let series: Named<Vec<f64>> = [("hip".to_string(), vec![0.0])].into_iter().collect();
    let sol = Solution {
        problem_sha256: Some("0".repeat(64)),
        accelerations: series.clone(),
        inverse_dynamics: series.clone(),
        controls: Some(series),
        energy_rate: Some(EnergyRate::default()),
        energy: Some(energy::EnergyAccount {
            duration_s: 0.0,
            muscles_J: Default::default(),
            per_muscle_J: Named::new(),
            total_J_per_kg: None,
            mean_W_per_kg: None,
            body_mass_kg: None,
            muscle_mass_kg: Named::new(),
            joint_damping_J: Named::new(),
        }),
        static_solved: Some(vec![true]),
        findings: Some(findings::Findings {
            active_threshold: 0.0,
            muscles: Named::new(),
            claims: Vec::new(),
            tracking: Named::new(),
            claims_holding: 0,
            negative_forces: Vec::new(),
        }),
        report: Some(Report::Other {
            name: "replay".into(),
            section: serde_json::json!({}),
        }),
        ..Solution::default()
    };
    let doc = serde_json::to_value(&sol).unwrap();
    let mut written: Vec<&str> = doc
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    written.retain(|k| *k != "replay");
    written.sort_unstable();
    let mut keys = KEYS.to_vec();
    keys.sort_unstable();
    assert_eq!(written, keys);
}

#[test]
fn a_back_end_may_not_be_named_like_a_key_or_a_shipped_back_end() {
    assert_eq!(check_backend_name("replay", None), Ok(()));
    assert_eq!(check_backend_name("my_solver2", None), Ok(()));
    for k in [BackendKind::Ipopt, BackendKind::Static, BackendKind::Cg] {
        assert_eq!(check_backend_name(k.name(), Some(k)), Ok(()));
        let e = check_backend_name(k.name(), None).unwrap_err();
        assert_eq!(e, BackendNameError::Shipped);
        assert!(e.to_string().contains("shipped back-end"), "{e}");
    }
    for key in KEYS {
        let e = check_backend_name(key, None).unwrap_err();
        assert_eq!(e, BackendNameError::SolutionKey, "{key}");
        assert!(
            e.to_string().contains("solution.json's own keys"),
            "{key}: {e}"
        );
    }
    assert_eq!(
        check_backend_name("simulate", None),
        Err(BackendNameError::Simulate)
    );
    for bad in ["", "2nd", "my solver", "a-b", "a.b", "é"] {
        let e = check_backend_name(bad, None).unwrap_err();
        assert_eq!(e, BackendNameError::NotIdentifier, "{bad:?}");
        assert!(e.to_string().contains("plain identifier"), "{bad:?}: {e}");
    }
    let e = check_backend_name("static", Some(BackendKind::Ipopt)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "the shipped back-end ipopt under another name"
    );
}
