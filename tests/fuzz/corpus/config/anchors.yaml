base: &b {x: 1, y: [1, 2]}
other: *b
%%set
other.x=2
