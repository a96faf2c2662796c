/// <reference types="vitest/config" />
// Vite build of the crowd editor. FastAPI serves webclient/dist at /editor/ (PLAN.md "Page"), so
// every asset URL is built under that base. `npm run dev` proxies the API to a local server.
import { defineConfig, type Plugin } from "vite";

/**
 * A <link rel="modulepreload"> for the editor chunk (ui/boot.ts, three.js) in index.html, so the
 * browser fetches and compiles it alongside the small entry chunk instead of only once main.ts
 * has run and called import() (docs/editor.md, "Loading path").
 */
function preloadEditorChunk(): Plugin {
  let base = "/";
  return {
    name: "robobarista-preload-editor-chunk",
    apply: "build",
    configResolved(config) {
      base = config.base;
    },
    transformIndexHtml: {
      order: "post",
      handler(_html, ctx) {
        const chunk = Object.values(ctx.bundle ?? {}).find((c) => c.type === "chunk" && !!c.facadeModuleId?.endsWith("/src/ui/boot.ts"));
        if (!chunk) return [];
        return [{ tag: "link", attrs: { rel: "modulepreload", crossorigin: true, href: `${base}${chunk.fileName}` }, injectTo: "head" }];
      },
    },
  };
}

export default defineConfig({
  base: "/editor/",
  plugins: [preloadEditorChunk()],
  build: {
    outDir: "dist",
    emptyOutDir: true,
    sourcemap: true,
    chunkSizeWarningLimit: 1200,
  },
  server: {
    proxy: {
      "/api": "http://127.0.0.1:8000",
      "/start": "http://127.0.0.1:8000",
    },
  },
  test: {
    include: ["src/**/*.test.ts"],
    environment: "node",
  },
});
