// Uncontended std::sync::Mutex lock + unlock, as the tick export takes `Shared::tick_out`
// once per poll; and the same behind an Option, as `with_tick_out` does.
use std::sync::Mutex;
use std::time::Instant;
fn main() {
    let m = Mutex::new(Some(0u64));
    let n = 10_000_000u64;
    for round in 0..3 {
        let t = Instant::now();
        for i in 0..n {
            let mut g = m.lock().unwrap();
            if let Some(v) = g.as_mut() { *v = v.wrapping_add(i); }
        }
        let ns = t.elapsed().as_nanos() as f64 / n as f64;
        println!("round {round}: {ns:.1} ns per lock+unlock");
    }
    println!("{:?}", m.lock().unwrap());
}
