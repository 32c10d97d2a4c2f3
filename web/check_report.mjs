// Opens a run folder's report.html in headless Chromium with every network
// request refused, and prints what a test checks, as JSON:
// { ready, canvas: screenshot of the 3D view (PNG path), rows, picked: the
// module the click on the view hit, its row selected, rowClick: the module
// a click on a row lit up }.
// Usage: node check_report.mjs RUN_DIR SCREENSHOT_DIR
import { chromium } from 'playwright-core';
import path from 'path';

const [runDir, shotDir] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-quic',
    '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const out = { requests: [] };
try {
  const context = await browser.newContext({ viewport: { width: 1400, height: 900 }, offline: true });
  // Only the folder's own files: anything else is recorded and refused.
  await context.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith('file://')) return route.continue();
    out.requests.push(url);
    return route.abort();
  });
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  await page.goto('file://' + path.resolve(runDir, 'report.html'));
  await page.waitForFunction(() => document.body.dataset.ready !== 'no', null, { timeout: 60000 });
  out.ready = await page.evaluate(() => document.body.dataset.ready);
  out.rows = await page.evaluate(() => document.querySelectorAll('tr[data-node]').length);
  out.canvas = path.join(shotDir, 'canvas.png');
  await page.locator('#model').screenshot({ path: out.canvas });
  // Click a module in the view: the first row's module whose centre the
  // view shows, then which row is selected.
  const names = await page.evaluate(() => [...document.querySelectorAll('tr[data-node]')].map((r) => r.dataset.node));
  for (const name of names) {
    const at = await page.evaluate((n) => window.swarmcast.view.screenPosition(n), name);
    const box = await page.locator('#model').boundingBox();
    if (!at || at[0] < box.x || at[1] < box.y || at[0] > box.x + box.width || at[1] > box.y + box.height) continue;
    await page.mouse.click(at[0], at[1]);
    const picked = await page.evaluate(() => window.swarmcast.view.selected());
    if (!picked) continue;
    const row = await page.evaluate(() => [...document.querySelectorAll('tr.selected')].map((r) => r.dataset.node));
    out.picked = { aimed: name, picked, selectedRows: row };
    break;
  }
  // Click the last module row: its module lights up in the view.
  const last = names[names.length - 1];
  await page.locator(`tr[data-node="${last}"]`).click();
  out.rowClick = { row: last, selected: await page.evaluate(() => window.swarmcast.view.selected()),
    selectedRows: await page.evaluate(() => [...document.querySelectorAll('tr.selected')].map((r) => r.dataset.node)) };
  // Sorting: a click on the module table's mass header orders its rows.
  out.sorted = await page.evaluate(() => {
    const rows = document.querySelectorAll('tr[data-node]');
    const table = rows[rows.length - 1].closest('table');
    const th = [...table.tHead.rows[0].cells].find((c) => c.textContent.startsWith('mass'));
    th.click();
    const column = [...table.tHead.rows[0].cells].indexOf(th);
    return [...table.tBodies[0].rows].filter((r) => r.dataset.node).map((r) => parseFloat(r.cells[column].textContent));
  });
  await page.locator('#model').scrollIntoViewIfNeeded();
  await page.screenshot({ path: path.join(shotDir, 'page.png') });
  out.errors = errors;
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
