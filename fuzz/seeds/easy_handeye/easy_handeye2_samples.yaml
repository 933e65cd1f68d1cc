samples:
  - robot:
      translation: {x: 0.1, y: 0.2, z: 0.3}
      rotation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
    tracking:
      translation: {x: 0.0, y: 0.0, z: 0.5}
      rotation: {x: 0.0, y: 0.0, z: 0.0, w: 1.0}
  - robot:
      translation: {x: 0.4, y: 0.5, z: 0.6}
      rotation: {x: 0.0, y: 0.0, z: 0.70710678118, w: 0.70710678118}
    tracking:
      translation: {x: 0.05, y: 0.0, z: 0.5}
      rotation: {x: 0.0, y: 0.70710678118, z: 0.0, w: 0.70710678118}
  - robot:
      translation: {x: -0.1, y: 0.0, z: 0.25}
      rotation: {x: 0.70710678118, y: 0.0, z: 0.0, w: 0.70710678118}
    tracking:
      translation: {x: 0.0, y: 0.05, z: 0.45}
      rotation: {x: 0.0, y: 0.0, z: 1.0, w: 0.0}
