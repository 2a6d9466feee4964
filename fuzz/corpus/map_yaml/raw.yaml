image: map.png
mode: raw
resolution: 0.1
origin: [-1.0, 2.0, 0.5]
negate: 1
occupied_thresh: 0.6
free_thresh: 0.2
