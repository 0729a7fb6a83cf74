// Opens tompc's replay.html from disk in headless Chromium and checks what it shows:
// no console error and no network request, the page reports ready, the geometry placements it
// draws at three times equal the log's forward kinematics (`tompc replay LOG --fk-check`) to
// 1e-6, moving the slider (and a key) changes the picture, and a screenshot has the robot's and
// the obstacle's colours where the page's camera projects them.
//
//   node replay_test.mjs --tompc BIN --page replay.html --log replay.json
//       [--shots DIR NAME:RUN[,RUN]...]   screenshots at the runs' closest approach
//       [--bench]                          print the page's size and time to first frame
//
// Chromium: /usr/bin/chromium (Debian's package), or $CHROMIUM.
import { chromium } from 'playwright-core';
import { execFileSync } from 'node:child_process';
import { statSync, mkdirSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const args = process.argv.slice(2);
const opt = (name) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : undefined;
};
const tompc = opt('--tompc');
const pagePath = resolve(opt('--page'));
const logPath = opt('--log') && resolve(opt('--log'));
const shotsDir = opt('--shots');
const shotSpecs = shotsDir ? args.slice(args.indexOf('--shots') + 2).filter((a) => !a.startsWith('--') && a.includes(':')) : [];
const bench = args.includes('--bench');

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures += 1;
}

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  // playwright gives the browser a fresh profile of its own
});

// RGBA pixels of a PNG screenshot, decoded by the browser (no image library needed here).
async function decodePng(ctx, png) {
  const p = await ctx.newPage();
  const px = await p.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width; c.height = img.height;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    return { w: img.width, h: img.height, rgba: Array.from(g.getImageData(0, 0, img.width, img.height).data) };
  }, png.toString('base64'));
  await p.close();
  return px;
}
// The median colour of the 5×5 pixels around (x, y).
function colourAt(img, x, y) {
  const cs = [[], [], []];
  for (let dy = -2; dy <= 2; dy++) for (let dx = -2; dx <= 2; dx++) {
    const u = Math.round(x) + dx, v = Math.round(y) + dy;
    if (u < 0 || v < 0 || u >= img.w || v >= img.h) continue;
    const k = 4 * (v * img.w + u);
    for (let c = 0; c < 3; c++) cs[c].push(img.rgba[k + c]);
  }
  return cs.map((a) => a.sort((p, q) => p - q)[a.length >> 1]);
}
const isRobot = ([r, g, b]) => b > r + 40 && b > g + 10;
const isObstacle = ([r, g, b]) => r > g + 60 && r > b + 60;

async function open(path) {
  const ctx = await browser.newContext({ viewport: { width: 1100, height: 700 } });
  const page = await ctx.newPage();
  const errors = [], requests = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('request', (r) => { if (!/^(data|blob|file):/.test(r.url())) requests.push(r.url()); });
  const wall = Date.now();
  await page.goto(pathToFileURL(path).href);
  await page.waitForFunction(() => window.tompcReplay && window.tompcReplay.ready === true, null, { timeout: 120000 });
  const firstFrameMs = await page.evaluate(() => window.tompcReplay.firstFrameMs);
  return { ctx, page, errors, requests, firstFrameMs, wallMs: Date.now() - wall };
}

// ---- the checks on one page ----
{
  const { ctx, page, errors, requests, firstFrameMs } = await open(pagePath);
  check(true, `page ready, first frame after ${firstFrameMs.toFixed(0)} ms`);
  const webgl = await page.evaluate(() => !!document.querySelector('#view canvas').getContext('webgl2'));
  check(webgl, 'WebGL2 renders (SwiftShader)');

  // placements against the log's forward kinematics, at three row times
  const times = await page.evaluate(() => {
    const t = window.tompcReplay.data.runs[0].t;
    return [t[0], t[t.length >> 1], t[t.length - 1]];
  });
  const fk = JSON.parse(execFileSync(tompc, ['replay', logPath, '--fk-check', times.join(','), '--run', '0']).toString());
  let worst = 0;
  for (const expected of fk) {
    const shown = await page.evaluate((t) => window.tompcReplay.poseAt(t, 0), expected.t);
    check(shown.length === expected.geometries.length, `t = ${expected.t}: ${shown.length} geometries drawn`);
    expected.geometries.forEach((g, k) => {
      const s = shown[k];
      if (s.name !== g.name) { check(false, `geometry ${k} is ${s.name}, not ${g.name}`); return; }
      g.position.forEach((v, c) => { worst = Math.max(worst, Math.abs(v - s.position[c])); });
      g.rotation.forEach((v, c) => { worst = Math.max(worst, Math.abs(v - s.rotation[c])); });
    });
  }
  check(worst <= 1e-6, `placements at t = ${times.map((t) => t.toFixed(3)).join(', ')} s equal the log's kinematics (largest difference ${worst.toExponential(2)})`);

  // the robot's and the obstacle's colours where the camera projects them, in a screenshot
  await page.evaluate(() => { window.tompcReplay.setRuns(0, -1); window.tompcReplay.setTime(window.tompcReplay.data.runs[0].t[0]); });
  const shot0 = await page.screenshot();
  const img = await decodePng(ctx, shot0);
  const spots = await page.evaluate(() => {
    const R = window.tompcReplay;
    const links = R.data.geometries.map((g, k) => R.project(R.linkCentre(k)));
    const obstacles = R.data.runs[0].obstacles.map((o, k) => R.project(R.obstacleCentre(k)));
    return { links, obstacles };
  });
  const robotHits = spots.links.filter((p) => isRobot(colourAt(img, p.x, p.y))).length;
  check(robotHits >= Math.ceil(0.8 * spots.links.length), `${robotHits} of ${spots.links.length} link centres show the robot's colour`);
  if (spots.obstacles.length > 0) {
    const c = colourAt(img, spots.obstacles[0].x, spots.obstacles[0].y);
    check(isObstacle(c), `the obstacle's centre shows the obstacle's colour (rgb ${c})`);
  }
  const bg = colourAt(img, 5, img.h - 180 - 5);
  check(!isRobot(bg) && !isObstacle(bg), `a corner shows neither (rgb ${bg})`);

  // moving the slider (a click on its track) changes the picture and the time
  const box = await page.locator('#time').boundingBox();
  await page.mouse.click(box.x + 0.75 * box.width, box.y + box.height / 2);
  const t1 = await page.evaluate(() => window.tompcReplay.time());
  const shot1 = await page.screenshot();
  check(t1 > 0.5 * (times[2] - times[0]), `the slider moved the time to ${t1.toFixed(3)} s`);
  check(!shot0.equals(shot1), 'the screenshot changed with the slider');
  // a key steps one row
  await page.evaluate(() => window.tompcReplay.setTime(window.tompcReplay.data.runs[0].t[3]));
  await page.locator('#view canvas').click({ position: { x: 5, y: 5 } });
  await page.keyboard.press('ArrowRight');
  const stepped = await page.evaluate(() => [window.tompcReplay.time(), window.tompcReplay.data.runs[0].t[4]]);
  check(Math.abs(stepped[0] - stepped[1]) < 1e-12, `→ steps one row (to ${stepped[0]} s)`);
  // play advances the time
  await page.evaluate(() => window.tompcReplay.setTime(window.tompcReplay.data.runs[0].t[0]));
  await page.keyboard.press(' ');
  await page.waitForTimeout(400);
  await page.keyboard.press(' ');
  const played = await page.evaluate(() => window.tompcReplay.time());
  check(played > 0, `space plays (t = ${played.toFixed(3)} s after 0.4 s)`);

  check(errors.length === 0, `no console error${errors.length ? `: ${errors.join(' | ')}` : ''}`);
  check(requests.length === 0, `no network request${requests.length ? `: ${requests.join(' ')}` : ''}`);
  if (bench) {
    console.log(JSON.stringify({ page: pagePath, bytes: statSync(pagePath).size, first_frame_ms: firstFrameMs }));
  }
  await ctx.close();
}

// ---- screenshots for the docs: `NAME.png:PAGE:RUN[,RUN][:AZIMUTH,ELEVATION]` at the first
// run's closest approach (the camera's azimuth and elevation in degrees, or the page's own) ----
if (shotsDir) {
  mkdirSync(shotsDir, { recursive: true });
  for (const spec of shotSpecs) {
    const [name, path, runList, camera] = spec.split(':');
    const [left, right = -1] = runList.split(',').map(Number);
    const { ctx, page, errors } = await open(resolve(path));
    const t = await page.evaluate(([l, r, cam]) => {
      const R = window.tompcReplay;
      R.setRuns(l, r);
      if (cam) R.setView(...cam.split(',').map(Number));
      const t = R.closestApproach(l);
      R.setTime(t);
      return t;
    }, [left, right, camera]);
    await page.screenshot({ path: join(shotsDir, name) });
    check(errors.length === 0, `${name}: runs ${runList} at t = ${t.toFixed(2)} s, no console error`);
    await ctx.close();
  }
}

// ---- the time to first frame of pages, five loads each ----
if (bench) {
  for (const path of args.slice(args.indexOf('--bench') + 1).filter((a) => a.endsWith('.html'))) {
    const ms = [];
    for (let k = 0; k < 5; k++) {
      const { ctx, firstFrameMs } = await open(resolve(path));
      ms.push(firstFrameMs);
      await ctx.close();
    }
    ms.sort((a, b) => a - b);
    console.log(JSON.stringify({ page: path, bytes: statSync(path).size, first_frame_ms_median: ms[2], first_frame_ms: ms }));
  }
}

await browser.close();
if (failures > 0) {
  console.log(`${failures} check(s) failed`);
  process.exit(1);
}
console.log('replay page: every check passed');
