// vc3d report runtime: draws the embedded 3D views (three.js + OrbitControls) and the declared
// charts (Chart.js). Data lives in <script type="application/json"> blocks written by vc3d-report.
// All 3D views share one WebGL renderer (browsers cap WebGL contexts at about 16) and copy its
// picture into their own 2D canvas; views with the same data-group share their camera.
(function () {
  'use strict';

  function decode(base64, ArrayType) {
    const bytes = Uint8Array.from(atob(base64), (c) => c.charCodeAt(0));
    return new ArrayType(bytes.buffer);
  }

  function readJson(id) {
    return JSON.parse(document.getElementById(id).textContent);
  }

  let shared = null;
  function renderer() {
    if (!shared) {
      const canvas = document.createElement('canvas');
      shared = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
      shared.setPixelRatio(1);
    }
    return shared;
  }

  function makeObject(layer, radius) {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(decode(layer.positions, Float32Array), 3));
    if (layer.colors) {
      geometry.setAttribute('color', new THREE.BufferAttribute(decode(layer.colors, Uint8Array), 3, true));
    }
    if (layer.faces) {
      geometry.setIndex(new THREE.BufferAttribute(decode(layer.faces, Uint32Array), 1));
      geometry.computeVertexNormals();
      return new THREE.Mesh(geometry, new THREE.MeshStandardMaterial({
        color: layer.colors ? 0xffffff : new THREE.Color(layer.colour || '#9fb4d6'), vertexColors: !!layer.colors,
        side: THREE.DoubleSide, roughness: 0.7, metalness: 0.0 }));
    }
    return new THREE.Points(geometry, new THREE.PointsMaterial({
      size: radius * 0.015, vertexColors: !!layer.colors,
      color: layer.colors ? 0xffffff : new THREE.Color(layer.colour || '#2a6fdb') }));
  }

  const groups = {};

  function makeView(canvas) {
    const data = readJson(canvas.dataset.src);
    const width = canvas.clientWidth || 320, height = canvas.clientHeight || 280;
    canvas.width = width;
    canvas.height = height;
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0xf4f5f7);
    const box = new THREE.Box3();
    const objects = [];
    // Bounds first (the point size depends on them), then the objects.
    for (const layer of data.layers) {
      const p = decode(layer.positions, Float32Array);
      for (let i = 0; i < p.length; i += 3) box.expandByPoint(new THREE.Vector3(p[i], p[i + 1], p[i + 2]));
    }
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    const radius = Math.max(sphere.radius, 1e-6);
    for (const layer of data.layers) objects.push(makeObject(layer, radius));
    objects.forEach((o) => scene.add(o));
    scene.add(new THREE.HemisphereLight(0xffffff, 0x444466, 0.9));
    const light = new THREE.DirectionalLight(0xffffff, 0.6);
    light.position.set(1, 2, 3);
    scene.add(light);
    const camera = new THREE.PerspectiveCamera(40, width / height, radius * 0.01, radius * 100);
    camera.up.set(0, data.up_z ? 0 : 1, data.up_z ? 1 : 0);
    const controls = new THREE.OrbitControls(camera, canvas);
    const group = canvas.dataset.group || '';
    const view = { canvas, camera, controls, draw: null };
    if (group && groups[group]) {
      // Same camera as the group's first view.
      const first = groups[group][0];
      camera.position.copy(first.camera.position);
      controls.target.copy(first.controls.target);
    } else {
      camera.position.copy(sphere.center).add(new THREE.Vector3(0.6, 0.5, 1.0).normalize().multiplyScalar(radius * 3));
      controls.target.copy(sphere.center);
    }
    controls.update();
    const ctx = canvas.getContext('2d');
    view.draw = () => {
      const r = renderer();
      r.setSize(width, height, false);
      r.render(scene, camera);
      ctx.drawImage(r.domElement, 0, 0, width, height);
    };
    let syncing = false;
    controls.addEventListener('change', () => {
      view.draw();
      if (!group || syncing) return;
      for (const other of groups[group]) {
        if (other === view) continue;
        other.camera.position.copy(camera.position);
        other.camera.quaternion.copy(camera.quaternion);
        other.controls.target.copy(controls.target);
        other.draw();
      }
    });
    if (group) (groups[group] = groups[group] || []).push(view);
    view.draw();
    return view;
  }

  const palette = ['#2a6fdb', '#e0632b', '#2e9e58', '#a34fc2', '#c9a227', '#1aa3a3', '#d94f87', '#6b7a8f'];

  function makeChart(canvas) {
    const spec = readJson(canvas.dataset.src);
    const datasets = spec.datasets.map((d, i) => ({
      label: d.label, data: d.data, showLine: spec.lines, borderColor: palette[i % palette.length],
      backgroundColor: palette[i % palette.length], pointRadius: spec.lines ? 2 : 5, borderWidth: 2 }));
    return new Chart(canvas, {
      type: 'scatter',
      data: { datasets },
      options: {
        animation: false, responsive: false, parsing: false,
        plugins: {
          title: { display: true, text: spec.title },
          legend: { position: datasets.length > 3 ? 'right' : 'bottom',
                  labels: { boxWidth: 12, font: { size: 11 } } },
          tooltip: { callbacks: { label: (c) => (c.raw.label ? c.raw.label + ': ' : c.dataset.label + ': ') +
            '(' + c.raw.x.toPrecision(4) + ', ' + c.raw.y.toPrecision(4) + ')' } },
        },
        scales: {
          x: { type: spec.x_log ? 'logarithmic' : 'linear', title: { display: true, text: spec.x_label } },
          y: { type: spec.y_log ? 'logarithmic' : 'linear', title: { display: true, text: spec.y_label } },
        },
      },
    });
  }

  const status = { views: 0, charts: 0, errors: [] };
  window.vc3dReport = status;
  document.querySelectorAll('canvas.vc3d-view').forEach((canvas) => {
    try { makeView(canvas); status.views += 1; } catch (e) { status.errors.push(String(e)); }
  });
  document.querySelectorAll('canvas.vc3d-chart').forEach((canvas) => {
    try { makeChart(canvas); status.charts += 1; canvas.dataset.drawn = '1'; } catch (e) { status.errors.push(String(e)); }
  });
  status.ready = true;
})();
