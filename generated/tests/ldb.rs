//! The generated LDB module (`models/ldb.chain`, the second mission) against the in-process
//! compiler: the same uncertain system, parameters and names.

use std::path::Path;

use skychain_compiler::lft_model::realize;
use skychain_compiler::lower::Mechanics;
use skychain_dsl::source::FsLoader;
use skychain_models::ldb;

#[test]
fn generated_ldb_is_the_compilers() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/ldb.chain");
    let out = skychain_dsl::check_file(&path, &FsLoader).expect("the model is readable");
    let module = out.module.as_ref().expect("the model checks");
    let mech = Mechanics::new(module).expect("the chain assembles");
    let lft = realize(&mech.symbolic, mech.parameters.uncertain.clone()).expect("realised");
    assert_eq!(ldb::uncertain_system(), &lft.system);
    assert_eq!(ldb::uncertain_parameters(), lft.system.parameters());
    assert_eq!(ldb::LFT.channels, lft.system.channels());
    assert_eq!(ldb::inputs::NAMES.as_slice(), mech.symbolic.inputs);
    assert_eq!(ldb::outputs::NAMES.as_slice(), mech.symbolic.outputs);
    assert!(
        ldb::PARAMETERS.iter().any(|p| p.angle),
        "theta_el is an angle"
    );
    let nominal = ldb::plant(&ldb::Parameters::NOMINAL).expect("generated plant");
    let interpreted = mech
        .numeric(&ldb::Parameters::NOMINAL.to_array())
        .expect("numeric model")
        .to_state_space()
        .expect("numeric plant");
    assert_eq!(nominal.states(), interpreted.states());
    let closed = skychain_compiler::lower::generalized_plant(module).expect("the loop builds");
    assert_eq!(ldb::generalized_plant(), Some(&closed));
    assert_eq!(ldb::SOURCE_FINGERPRINT, out.sources.fingerprint());
}
