// vc3d report runtime: draws the embedded 3D views (three.js + OrbitControls) and charts
// (Chart.js). Data lives in <script type="application/json"> blocks written by vc3d-report.
(function () {
  'use strict';

  function decode(base64, ArrayType) {
    const bytes = Uint8Array.from(atob(base64), (c) => c.charCodeAt(0));
    return new ArrayType(bytes.buffer);
  }

  function readJson(id) {
    return JSON.parse(document.getElementById(id).textContent);
  }

  function makeView(canvas) {
    const data = readJson(canvas.dataset.src);
    const positions = decode(data.positions, Float32Array);
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
    if (data.colors) {
      const colors = decode(data.colors, Uint8Array);
      geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3, true));
    }
    geometry.computeBoundingSphere();
    const sphere = geometry.boundingSphere;
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0xf4f5f7);
    let object;
    if (data.faces) {
      geometry.setIndex(new THREE.BufferAttribute(decode(data.faces, Uint32Array), 1));
      geometry.computeVertexNormals();
      const material = new THREE.MeshStandardMaterial({
        color: data.colors ? 0xffffff : 0x9fb4d6, vertexColors: !!data.colors,
        side: THREE.DoubleSide, roughness: 0.7, metalness: 0.0 });
      object = new THREE.Mesh(geometry, material);
      scene.add(new THREE.HemisphereLight(0xffffff, 0x444466, 0.9));
      const light = new THREE.DirectionalLight(0xffffff, 0.6);
      light.position.set(1, 2, 3);
      scene.add(light);
    } else {
      const material = new THREE.PointsMaterial({
        size: sphere.radius * 0.012, vertexColors: !!data.colors, color: data.colors ? 0xffffff : 0x2a6fdb });
      object = new THREE.Points(geometry, material);
    }
    scene.add(object);
    const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setSize(canvas.clientWidth || 360, canvas.clientHeight || 300, false);
    const camera = new THREE.PerspectiveCamera(40, (canvas.clientWidth || 360) / (canvas.clientHeight || 300),
      sphere.radius * 0.01, sphere.radius * 100);
    camera.position.copy(sphere.center).add(new THREE.Vector3(0.6, 0.5, 1.0).normalize().multiplyScalar(sphere.radius * 3));
    camera.up.set(0, data.up_z ? 0 : 1, data.up_z ? 1 : 0);
    const controls = new THREE.OrbitControls(camera, canvas);
    controls.target.copy(sphere.center);
    controls.update();
    const draw = () => renderer.render(scene, camera);
    controls.addEventListener('change', draw);
    draw();
    return { canvas, controls, draw };
  }

  function makeChart(canvas) {
    const spec = readJson(canvas.dataset.src);
    return new Chart(canvas, {
      type: spec.type || 'line',
      data: { datasets: spec.datasets },
      options: {
        animation: false, responsive: false, parsing: false,
        plugins: { title: { display: true, text: spec.title }, legend: { position: 'bottom' } },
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
    try { makeChart(canvas); status.charts += 1; } catch (e) { status.errors.push(String(e)); }
  });
  status.ready = true;
})();
