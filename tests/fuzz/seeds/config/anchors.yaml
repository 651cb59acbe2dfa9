robot: &r walker2d
shift: none
source: *r
batch_size: [1, 2]
steps: !!str 10
