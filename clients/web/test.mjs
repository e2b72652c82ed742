// Drives the viewer in headless Chromium (playwright-core, Debian's chromium): the page
// loads, creates a session, draws at least 10 streamed meshes (canvas pixels differ from the
// background and change over time), shows a server frame, and logs no console errors.
// Usage: node clients/web/test.mjs URL OUTDIR   (clients/web/test.sh runs it)
import { createRequire } from "node:module";
import { writeFileSync } from "node:fs";
const require = createRequire(new URL("../../.ci/package.json", import.meta.url));
const { chromium } = require("playwright-core");

const [url, out] = process.argv.slice(2);
const fail = (msg) => { console.error("FAIL:", msg); process.exitCode = 1; throw new Error(msg); };
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist"],
});
const errors = [];
try {
  const page = await browser.newPage({ viewport: { width: 1000, height: 600 } });
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  page.on("pageerror", (e) => errors.push(String(e)));
  // A server with tokens: the page takes TOONWATER_TOKEN from its #token= fragment.
  const token = process.env.TOONWATER_TOKEN;
  await page.goto(token ? `${url}#token=${encodeURIComponent(token)}` : url);
  await page.waitForFunction(() => document.querySelectorAll("#preset option").length > 0);
  await page.selectOption("#preset", "drop");
  await page.click("#create");
  await page.waitForFunction(() => /session s[a-z2-7]+/.test(document.getElementById("status").textContent));
  await page.click("#play");
  const count = (what) => page.evaluate((w) => Number((document.getElementById("status").textContent.match(new RegExp(w + " (\\d+)")) || [0, 0])[1]), what);
  await page.waitForFunction(() => /meshes drawn (\d+)/.test(document.getElementById("status").textContent) &&
    Number(document.getElementById("status").textContent.match(/meshes drawn (\d+)/)[1]) >= 10, null, { timeout: 60000 });
  // Pixels: how many differ from the background colour, and a signature to compare later.
  const pixels = () => page.evaluate(() => {
    const c = document.getElementById("gl"), g = c.getContext("webgl2");
    const w = c.width, h = c.height, px = new Uint8Array(w * h * 4);
    g.readPixels(0, 0, w, h, g.RGBA, g.UNSIGNED_BYTE, px);
    let fg = 0, sig = 0;
    for (let i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - 237) + Math.abs(px[i + 1] - 242) + Math.abs(px[i + 2] - 250) > 12) { fg++; sig = (sig * 31 + i) % 1000000007; }
    }
    return { fg, sig, total: w * h };
  });
  const a = await pixels();
  await page.screenshot({ path: `${out}/viewer-mesh-1.png` });
  await page.waitForFunction((n) => Number(document.getElementById("status").textContent.match(/meshes drawn (\d+)/)[1]) >= n + 8, await count("meshes drawn"), { timeout: 60000 });
  const b = await pixels();
  await page.screenshot({ path: `${out}/viewer-mesh-2.png` });
  console.log("meshes drawn", await count("meshes drawn"), "foreground pixels", a.fg, b.fg);
  if (a.fg < 500) fail(`only ${a.fg} of ${a.total} canvas pixels differ from the background`);
  if (a.sig === b.sig && a.fg === b.fg) fail("the canvas did not change between meshes");
  // The server's cartoon frames.
  await page.check("input[value=frame]");
  await page.waitForFunction(() => { const i = document.getElementById("frame"); return i.complete && i.naturalWidth > 0 && i.src.startsWith("blob:"); }, null, { timeout: 60000 });
  await page.screenshot({ path: `${out}/viewer-frame.png` });
  console.log("frames shown", await count("frames shown"));
  if (errors.length) fail("console errors: " + errors.join(" | "));
  writeFileSync(`${out}/ok`, "ok\n");
  console.log("web viewer ok");
} finally {
  await browser.close();
}
