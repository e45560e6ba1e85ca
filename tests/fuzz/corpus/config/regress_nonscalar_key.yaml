base: &b {x: 1, y: 1,[ 2]}
other: Ñb
%%set
'ther.x=1
