// Opens a vc3d report in headless Chromium (Debian's /usr/bin/chromium, driven by playwright-core)
// and checks what a reader sees: every picture loads, each 3D view draws a non-blank canvas, a
// drag rotates the view (and its linked views), every mesh of the Problem 3 table has a drawn 3D
// view, each capability (rendering, nerf, points, surface) has its speed-against-error chart,
// charts exist with named axes, no script error. Saves one screenshot per problem heading and
// per question heading into SCREENSHOT_DIR.
// Usage: node browser_test.cjs PLAYWRIGHT_CORE_DIR REPORT_HTML SCREENSHOT_DIR
'use strict';
const fs = require('fs');
const path = require('path');
const [playwrightDir, reportHtml, screenshotDir] = process.argv.slice(2);
const { chromium } = require(playwrightDir);

function fail(message) {
  console.error('browser test: FAIL: ' + message);
  process.exitCode = 1;
}

(async () => {
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync', '--disable-quic'],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    page.on('requestfailed', (r) => errors.push('request failed: ' + r.url()));
    await page.goto('file://' + path.resolve(reportHtml));
    await page.waitForFunction(() => window.vc3dReport && window.vc3dReport.ready, null, { timeout: 60000 });

    const images = await page.evaluate(async () => {
      const list = Array.from(document.images);
      await Promise.all(list.map((img) => img.decode().catch(() => {})));
      return list.map((img) => ({ alt: img.alt, ok: img.complete && img.naturalWidth > 0 }));
    });
    const broken = images.filter((i) => !i.ok);
    if (broken.length) fail(broken.length + ' pictures did not load: ' + broken.map((i) => i.alt).join(', '));

    const status = await page.evaluate(() => window.vc3dReport);
    const viewCount = await page.locator('canvas.vc3d-view').count();
    const chartCount = await page.locator('canvas.vc3d-chart').count();
    if (status.errors.length) fail('report script errors: ' + status.errors.join('; '));
    if (status.views !== viewCount) fail(`${status.views} of ${viewCount} 3D views were created`);
    if (status.charts !== chartCount) fail(`${status.charts} of ${chartCount} charts were created`);

    // Fraction of a view's pixels that differ from its background.
    const coverage = (index) => page.evaluate((i) => {
      const canvas = document.querySelectorAll('canvas.vc3d-view')[i];
      const ctx = canvas.getContext('2d');
      const px = ctx.getImageData(0, 0, canvas.width, canvas.height).data;
      let differing = 0;
      for (let k = 0; k < px.length; k += 4) {
        if (Math.abs(px[k] - 0xf4) + Math.abs(px[k + 1] - 0xf5) + Math.abs(px[k + 2] - 0xf7) > 24) differing++;
      }
      return { fraction: differing / (px.length / 4), url: canvas.toDataURL(), key: canvas.dataset.key || '' };
    }, index);

    const drawn = new Map();  // key -> fraction
    for (let i = 0; i < viewCount; i++) {
      const { fraction, key } = await coverage(i);
      drawn.set(key, fraction);
      if (!(fraction > 0.002)) fail(`3D view ${i} (${key}) looks blank (${(100 * fraction).toFixed(3)}% drawn)`);
    }

    // Every mesh the Problem 3 table compares has a non-blank view.
    const p3Rows = await page.evaluate(() =>
      Array.from(document.querySelectorAll('#p3-table tr[data-key]')).map((tr) => tr.dataset.key));
    for (const key of p3Rows) {
      if (!drawn.has(key)) fail(`the Problem 3 mesh ${key} has no 3D view`);
      else if (!(drawn.get(key) > 0.002)) fail(`the Problem 3 mesh ${key} has a blank 3D view`);
    }

    // Each capability has its speed-against-error chart, drawn, with titled axes.
    const charts = await page.evaluate(() => Array.from(document.querySelectorAll('canvas.vc3d-chart')).map((c) => {
      const spec = JSON.parse(document.getElementById(c.dataset.src).textContent);
      return { capability: c.dataset.capability || '', drawn: c.dataset.drawn === '1', x: spec.x_label,
               y: spec.y_label, series: spec.datasets.length };
    }));
    for (const capability of ['rendering', 'nerf', 'points', 'surface']) {
      const mine = charts.filter((c) => c.capability === capability);
      if (!mine.length) fail(`no speed-against-error chart for ${capability}`);
      for (const c of mine) {
        if (!c.drawn) fail(`the ${capability} chart was not drawn`);
        if (!c.series) fail(`the ${capability} chart has no series`);
      }
    }
    for (const c of charts) {
      if (!c.x || !c.y) fail(`a chart has an unnamed axis (${c.x} / ${c.y})`);
    }

    // A drag turns the first view, and the views linked with it turn too.
    if (viewCount > 0) {
      const index = await page.evaluate(() => {
        const all = Array.from(document.querySelectorAll('canvas.vc3d-view'));
        const linked = all.findIndex((c) => c.dataset.group === 'p3');
        return linked >= 0 ? linked : 0;
      });
      const canvas = page.locator('canvas.vc3d-view').nth(index);
      await canvas.scrollIntoViewIfNeeded();
      const before = (await coverage(index)).url;
      const partner = await page.evaluate((i) => {
        const all = Array.from(document.querySelectorAll('canvas.vc3d-view'));
        const g = all[i].dataset.group;
        return g ? all.findIndex((c, k) => k !== i && c.dataset.group === g) : -1;
      }, index);
      const partnerBefore = partner >= 0 ? (await coverage(partner)).url : null;
      const box = await canvas.boundingBox();
      await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
      await page.mouse.down();
      await page.mouse.move(box.x + box.width / 2 + 90, box.y + box.height / 2 + 30, { steps: 8 });
      await page.mouse.up();
      if (before === (await coverage(index)).url) fail('dragging a 3D view did not change it');
      if (partner >= 0 && partnerBefore === (await coverage(partner)).url) {
        fail('dragging a 3D view did not turn the view linked with it');
      }
    }
    if (errors.length) fail('page errors: ' + errors.join('; '));

    // Screenshots: one per problem and per question heading, the screen a reader sees there.
    fs.mkdirSync(screenshotDir, { recursive: true });
    const anchors = await page.evaluate(() =>
      Array.from(document.querySelectorAll('section[id], h3[id]')).map((e) => e.id));
    for (const id of anchors) {
      await page.evaluate((a) => {
        const e = document.getElementById(a);
        window.scrollTo(0, e.getBoundingClientRect().top + window.scrollY - 40);
      }, id);
      await page.screenshot({ path: path.join(screenshotDir, id + '.png'), fullPage: false });
    }
    console.log(`browser test: ${images.length} pictures, ${viewCount} 3D views (${p3Rows.length} Problem 3 meshes), ` +
                `${chartCount} charts checked; ${anchors.length} screenshots in ${screenshotDir}`);
  } finally {
    await browser.close();
  }
})().catch((e) => { fail(String(e && e.stack || e)); });
