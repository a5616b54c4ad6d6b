// Runs lcm-spy (lcm.spy.Spy) in this JVM and reads back what its window shows: the channel
// table's rows as tab-separated lines on stdout, then a screenshot of the window.
//
//   java -cp TYPES.jar:lcm.jar:<lcm-spy's jars>:CLASSES SpyTable SETTLE_S SNAPSHOTS PNG [lcm-spy args]
//
// Waits until the table has a row, then SETTLE_S seconds (lcm-spy's Hz column is the count of
// the last whole second, so the first update after a channel appears is partial), then prints
// SNAPSHOTS readings of the table one second apart:
//
//   COLUMNS <tab> Channel <tab> Type <tab> ...      once, the table's own column names
//   ROW <tab> n <tab> cell <tab> cell ...           every row of reading n, as the window sorts them
//   SCREENSHOT <tab> PNG                            after the last reading
//
// and exits. Used by components/fluentpick/tests/spy_window.rs (needs a display, e.g. Xvfb).

import java.awt.Component;
import java.awt.Container;
import java.awt.Frame;
import java.awt.Rectangle;
import java.awt.Robot;
import java.awt.image.BufferedImage;
import java.io.File;
import java.util.ArrayList;
import java.util.List;
import java.util.concurrent.atomic.AtomicReference;
import javax.imageio.ImageIO;
import javax.swing.JTable;
import javax.swing.SwingUtilities;

public class SpyTable {
    static final int WIDTH = 960;
    static final int HEIGHT = 340;

    static JTable findTable(Component c) {
        if (c instanceof JTable) return (JTable) c;
        if (c instanceof Container) {
            for (Component child : ((Container) c).getComponents()) {
                JTable t = findTable(child);
                if (t != null) return t;
            }
        }
        return null;
    }

    /** The lcm-spy frame and its channel table, read on the event thread. */
    static Object[] spyWindow() throws Exception {
        AtomicReference<Object[]> found = new AtomicReference<>();
        SwingUtilities.invokeAndWait(() -> {
            for (Frame f : Frame.getFrames()) {
                if (!f.isShowing()) continue;
                JTable t = findTable(f);
                if (t != null) {
                    found.set(new Object[] {f, t});
                    return;
                }
            }
        });
        return found.get();
    }

    static List<String[]> read(JTable t, boolean header) throws Exception {
        List<String[]> rows = new ArrayList<>();
        SwingUtilities.invokeAndWait(() -> {
            int cols = t.getColumnCount();
            if (header) {
                String[] h = new String[cols];
                for (int c = 0; c < cols; c++) h[c] = t.getColumnName(c);
                rows.add(h);
            }
            for (int r = 0; r < t.getRowCount(); r++) {
                String[] row = new String[cols];
                for (int c = 0; c < cols; c++) {
                    Object v = t.getValueAt(r, c);
                    row[c] = v == null ? "" : v.toString().trim();
                }
                rows.add(row);
            }
        });
        return rows;
    }

    static void fail(String why) {
        System.err.println("SpyTable: " + why);
        System.out.flush();
        System.exit(2);
    }

    public static void main(String[] args) throws Exception {
        if (args.length < 3) fail("usage: SpyTable SETTLE_S SNAPSHOTS PNG [lcm-spy args]");
        double settle = Double.parseDouble(args[0]);
        int snapshots = Integer.parseInt(args[1]);
        File png = new File(args[2]);
        String[] spyArgs = java.util.Arrays.copyOfRange(args, 3, args.length);

        lcm.spy.Spy.main(spyArgs);

        long deadline = System.currentTimeMillis() + 15000;
        Object[] w;
        while ((w = spyWindow()) == null) {
            if (System.currentTimeMillis() > deadline) fail("no lcm-spy window with a table");
            Thread.sleep(50);
        }
        Frame frame = (Frame) w[0];
        JTable table = (JTable) w[1];
        // Wide enough for the longest channel names and 1 kHz bandwidths, as high as ~16 rows
        // (lcm-spy opens at 800x600, mostly empty), as a user would resize it.
        SwingUtilities.invokeAndWait(() -> frame.setSize(WIDTH, HEIGHT));
        while (read(table, false).isEmpty()) {
            if (System.currentTimeMillis() > deadline) fail("lcm-spy received nothing");
            Thread.sleep(50);
        }
        Thread.sleep((long) (settle * 1000));

        for (int n = 0; n < snapshots; n++) {
            if (n > 0) Thread.sleep(1000);
            List<String[]> rows = read(table, n == 0);
            int first = 0;
            if (n == 0) {
                System.out.println("COLUMNS\t" + String.join("\t", rows.get(0)));
                first = 1;
            }
            for (String[] row : rows.subList(first, rows.size())) {
                System.out.println("ROW\t" + n + "\t" + String.join("\t", row));
            }
        }

        // Let the last table update paint, then capture the window as the screen shows it.
        Thread.sleep(300);
        AtomicReference<Rectangle> bounds = new AtomicReference<>();
        SwingUtilities.invokeAndWait(() -> {
            frame.toFront();
            bounds.set(new Rectangle(frame.getLocationOnScreen(), frame.getSize()));
        });
        BufferedImage shot = new Robot().createScreenCapture(bounds.get());
        if (!ImageIO.write(shot, "png", png)) fail("no PNG writer");
        System.out.println("SCREENSHOT\t" + png.getPath());
        System.out.flush();
        System.exit(0);
    }
}
