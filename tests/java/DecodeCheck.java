// Decodes LCM messages that the C++ side encoded (tests/lcm_encode_samples.cpp)
// with the classes of pcc_lcmtypes.jar, and prints every field as name=value
// (doubles as their IEEE-754 bits in hex), one per line, for the comparison in
// tests/java/check_types.sh. Decoding checks the type fingerprint, so this also
// proves that the Java and C++ fingerprints agree.
//   java -cp lcm.jar:pcc_lcmtypes.jar:decode_check.jar DecodeCheck TYPE FILE
import java.lang.reflect.Array;
import java.lang.reflect.Field;
import java.lang.reflect.Modifier;
import java.nio.file.Files;
import java.nio.file.Paths;

public class DecodeCheck {
  static String show(Object v) {
    if (v instanceof Double) return String.format("%016x", Double.doubleToRawLongBits((Double) v));
    return String.valueOf(v);
  }

  public static void main(String[] args) throws Exception {
    byte[] data = Files.readAllBytes(Paths.get(args[1]));
    Class<?> type = Class.forName("pcc." + args[0]);
    Object msg = type.getConstructor(byte[].class).newInstance((Object) data);
    for (Field f : type.getFields()) {
      if (Modifier.isStatic(f.getModifiers())) continue;  // constants and the fingerprint
      Object v = f.get(msg);
      if (v != null && v.getClass().isArray()) {
        for (int i = 0; i < Array.getLength(v); ++i) System.out.println(f.getName() + "[" + i + "]=" + show(Array.get(v, i)));
      } else {
        System.out.println(f.getName() + "=" + show(v));
      }
    }
  }
}
