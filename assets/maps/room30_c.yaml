# 30 obstacle cells, drawn by neuromod.maps.random_map(30, map_seed=3, placement='connected').
name: room30_c
wrap: false
cell_size: 0.4
grid:
  - ".....#.##."
  - "#........."
  - "...#...##."
  - ".#..##...."
  - "...#..#..#"
  - "#.#.#.##.."
  - "##......#."
  - "....#....."
  - "..#.#.#..#"
  - "#..#..#..#"
