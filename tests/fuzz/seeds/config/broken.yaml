robot: ant
shift: gravity
algo: uotdf
backbone: cql
{bad: [1, 2}
