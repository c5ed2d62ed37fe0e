controller: &c {sample_time: 2e-4}
other: *c
