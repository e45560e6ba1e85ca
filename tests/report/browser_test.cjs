// Opens a vc3d report in headless Chromium (Debian's /usr/bin/chromium, driven by playwright-core)
// and checks what a reader sees: every picture loads, each 3D view draws a non-blank canvas, a
// drag rotates the view, charts exist, no script error. Saves a screenshot.
// Usage: node browser_test.cjs PLAYWRIGHT_CORE_DIR REPORT_HTML SCREENSHOT_PNG
'use strict';
const path = require('path');
const [playwrightDir, reportHtml, screenshot] = process.argv.slice(2);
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
    await page.waitForFunction(() => window.vc3dReport && window.vc3dReport.ready, null, { timeout: 30000 });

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

    // Fraction of a canvas's pixels that differ from its background.
    const coverage = (index) => page.evaluate((i) => {
      const canvas = document.querySelectorAll('canvas.vc3d-view')[i];
      const probe = document.createElement('canvas');
      probe.width = canvas.width; probe.height = canvas.height;
      const ctx = probe.getContext('2d');
      ctx.drawImage(canvas, 0, 0);
      const px = ctx.getImageData(0, 0, probe.width, probe.height).data;
      let differing = 0;
      for (let k = 0; k < px.length; k += 4) {
        if (Math.abs(px[k] - 0xf4) + Math.abs(px[k + 1] - 0xf5) + Math.abs(px[k + 2] - 0xf7) > 24) differing++;
      }
      return { fraction: differing / (px.length / 4), url: canvas.toDataURL() };
    }, index);

    for (let i = 0; i < viewCount; i++) {
      const { fraction } = await coverage(i);
      if (!(fraction > 0.002)) fail(`3D view ${i} looks blank (${(100 * fraction).toFixed(3)}% drawn)`);
    }
    if (viewCount > 0) {
      const canvas = page.locator('canvas.vc3d-view').first();
      await canvas.scrollIntoViewIfNeeded();
      const before = (await coverage(0)).url;
      const box = await canvas.boundingBox();
      await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
      await page.mouse.down();
      await page.mouse.move(box.x + box.width / 2 + 90, box.y + box.height / 2 + 30, { steps: 8 });
      await page.mouse.up();
      const after = (await coverage(0)).url;
      if (before === after) fail('dragging the first 3D view did not change it');
    }
    if (errors.length) fail('page errors: ' + errors.join('; '));
    await page.screenshot({ path: screenshot, fullPage: false });
    console.log(`browser test: ${images.length} pictures, ${viewCount} 3D views, ${chartCount} charts checked; ` +
                `screenshot ${screenshot}`);
  } finally {
    await browser.close();
  }
})().catch((e) => { fail(String(e && e.stack || e)); });
