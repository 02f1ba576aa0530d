//! The web API's run bodies, as any client could send them: parsed and checked for each
//! activity. Must never panic; a refusal is an ApiError with a 4xx status.
#![no_main]
use dynlab_activities::all;
use dynlab_web::RunRequest;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, body)) = data.split_first() else {
        return;
    };
    let activities = all();
    let a = activities[pick as usize % activities.len()];
    match RunRequest::parse(a, body) {
        Ok(req) => {
            assert!(req.numerics.samples.is_some_and(|n| n >= 2));
            assert!(a.check(&req.params).is_ok());
        }
        Err(e) => assert!(e.status.is_client_error(), "{e:?}"),
    }
});
