//! Every CDR message decoder of the node on hostile bytes: the first byte
//! picks the type, the rest is the payload. A decoder may refuse (a typed
//! error), never panic; what it accepts encodes to bytes that decode again
//! to the same encoding.
#![no_main]

use lbcbf_node::msgs::{
    DiagnosticArray, DiagnosticStatus, LaserScan, OccupancyGridMsg, Odometry, RosMessage,
    TfMessage, Twist, TwistStamped,
};
use lbcbf_node::viz_msgs::MarkerArray;
use libfuzzer_sys::fuzz_target;

fn check<M: RosMessage>(payload: &[u8]) {
    if let Ok(m) = M::from_cdr(payload) {
        let bytes = m.to_cdr();
        let again = M::from_cdr(&bytes).expect("an encoded message decodes");
        assert_eq!(again.to_cdr(), bytes, "encode(decode(x)) is a fixed point");
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&kind, payload)) = data.split_first() else {
        return;
    };
    match kind % 10 {
        0 => check::<Twist>(payload),
        1 => check::<TwistStamped>(payload),
        2 => check::<Odometry>(payload),
        3 => check::<OccupancyGridMsg>(payload),
        4 => check::<LaserScan>(payload),
        5 => check::<TfMessage>(payload),
        6 => check::<DiagnosticStatus>(payload),
        7 => check::<DiagnosticArray>(payload),
        8 => check::<MarkerArray>(payload),
        _ => {
            // the node's own dispatch, as its subscribers call it
            for topic in lbcbf_node::Topic::ALL {
                let _ = lbcbf_node::decode(topic, payload);
            }
        }
    }
});
